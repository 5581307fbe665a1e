"""Process-wide settings while a real-time world and planner threads share this process (asynchronous mode)."""
from __future__ import annotations

import gc
import sys
from contextlib import contextmanager

import torch

GIL_SWITCH_INTERVAL = 2e-4  # s, while an asynchronous episode runs (CPython's default: 5e-3)


@contextmanager
def real_time_process():
    """GIL switch interval, one torch CPU thread and a frozen garbage collector, undone on exit."""
    switch_interval, torch_threads = sys.getswitchinterval(), torch.get_num_threads()
    # the world (500 Hz) and the planners share the GIL: at CPython's default 5 ms switch interval a thread
    # that runs Python without releasing it can hold the other one up for longer than a world step
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    # one torch CPU thread: the host-side torch work here is batch-1 (the world's prior) or tiny (the plan's
    # table); with the 16-core GPU machine's default of 16 threads the world's prior forward took 2.2 ms
    # median, 19 ms p95 beside a planner thread, and the world stalled up to 28 ms (H100, 2026-12-14)
    torch.set_num_threads(1)
    # with torch, MuJoCo and Warp loaded a full garbage collection walks ~700k objects (measured 190 ms on
    # the 2-core CI CPU) while holding the GIL; the setup's objects outlive the episode, so move them out of
    # the collector's sight for the episode (collections then see only what the episode allocates)
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        sys.setswitchinterval(switch_interval)
        torch.set_num_threads(torch_threads)
        gc.unfreeze()
