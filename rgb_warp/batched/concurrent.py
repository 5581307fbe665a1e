"""Several batches at once, each in its own thread and CUDA stream.

A pushed batch on the GPU is latency-bound: its forecasts step the world's model a thousand times in a row, ~1 ms
a step whatever the batch's size (scripts/benchmark_foresight.py), so the GPU idles between one step's small
kernels. Batches on separate streams fill those gaps. They are built one after the other (building compiles,
captures CUDA graphs and synchronizes the device), then run together; each batch's first plan captures its
planning graph in its thread (thread-local capture, rgb_warp.backends.base.WARP_STREAM_LOCK). On the CPU the
threads share the cores and the results equal those of one batch at a time.
"""
from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import torch

from rgb_warp.batched.runner import EpisodeResult, PreparedBatch


def run_concurrently(batches: Sequence[PreparedBatch]) -> list[list[EpisodeResult]]:
    """Each prepared batch's results, in order, from all of them run at once."""
    batches = list(batches)
    if len(batches) == 1:
        return [batches[0].run()]
    devices = {batch.device for batch in batches}
    if len(devices) > 1:
        raise ValueError(f"batches run at once must share a device, got {sorted(map(str, devices))}")
    device = devices.pop()
    eager = [k for k, batch in enumerate(batches) if batch.eager_warp_worlds and device.type == "cuda"]
    if eager:
        raise ValueError(f"batches {eager} step their worlds eagerly (graph capture failed): run them one at a time")
    if device.type == "cuda":
        torch.cuda.synchronize(device)  # what the builds queued on the default stream, before other streams read it

    def run(batch: PreparedBatch) -> list[EpisodeResult]:
        if device.type != "cuda":
            return batch.run()
        with torch.cuda.stream(torch.cuda.Stream(device)):
            return batch.run()

    with ThreadPoolExecutor(len(batches), thread_name_prefix="batch") as pool:
        return list(pool.map(run, batches))
