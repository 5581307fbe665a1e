"""Where the asynchronous loop's wall time goes, beyond run_warp.py's metrics: per-phase timings of the planner
thread and the world's controller call, the prior's forward pass, a GIL probe (how late a third thread wakes
from a 1 ms sleep: large values mean one thread held the GIL for that long) and the container's CPU-quota
throttling counters before and after.

    python scripts/diagnose_async.py --backend warp -N 128 --planner-dt 0.005 --threads 1 --duration 4
"""
from __future__ import annotations

import argparse
import gc
import os
import threading
import time

import numpy as np
import torch

import rgb_warp.prior as prior
from rgb_warp.config import LoopConfig
from rgb_warp.controllers import AsyncRGB, RGBController
from rgb_warp.factory import load_setup, make_controller, planner_options
from rgb_warp.loop import run_episode
from rgb_warp.mppi import MPPIConfig, Plan
from rgb_warp.tasks import get_task

CGROUP_FILES = ("/sys/fs/cgroup/cpu.max", "/sys/fs/cgroup/cpu.stat", "/sys/fs/cgroup/cpu/cpu.cfs_quota_us",
                "/sys/fs/cgroup/cpu/cpu.stat")


def cgroup_cpu() -> str:
    found = [f"{f}: {open(f).read().strip()}".replace("\n", ", ") for f in CGROUP_FILES if os.path.exists(f)]
    return "; ".join(found) or "no cgroup CPU files"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--backend", default="warp", choices=["warp", "mujoco"])
    p.add_argument("-N", "--num-samples", type=int, default=128)
    p.add_argument("--planner-dt", type=float, default=0.005)
    p.add_argument("--threads", type=int, default=1, help="planner threads")
    p.add_argument("--duration", type=float, default=4.0)
    args = p.parse_args()
    setup = load_setup(planner=planner_options("fast", args.planner_dt))
    ctrl = make_controller(setup, get_task("straight_walk"), "rgb", MPPIConfig(num_samples=args.num_samples),
                           backend=args.backend, loop=LoopConfig(mode="async", planner_threads=args.threads))
    times: dict[str, list[float]] = {k: [] for k in ("world act", "prior forward", "warm start", "table", "gil probe")}

    def timed(name, fn):
        def wrapper(*a, **k):
            start = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                times[name].append(time.perf_counter() - start)
        return wrapper

    AsyncRGB.act = timed("world act", AsyncRGB.act)
    RGBController.mean_knots = timed("warm start", RGBController.mean_knots)
    Plan.targets = timed("table", Plan.targets)
    prior.PriorController.targets = timed("prior forward", prior.PriorController.targets)
    stop = threading.Event()

    def probe():
        while not stop.is_set():
            start = time.perf_counter()
            time.sleep(0.001)
            if times["world act"]:  # from the world's first step on (not the episode's set-up)
                times["gil probe"].append(time.perf_counter() - start - 0.001)

    gc_start = []

    def gc_timer(phase, info):
        # a full collection walks every Python object and holds the GIL throughout
        if phase == "start":
            gc_start.append(time.perf_counter())
        elif gc_start:
            elapsed = time.perf_counter() - gc_start.pop()
            if times["world act"]:  # not the episode's own collection before it starts (then it freezes the setup)
                times.setdefault(f"gc gen {info['generation']}", []).append(elapsed)

    gc.callbacks.append(gc_timer)
    threading.Thread(target=probe, daemon=True).start()
    print(f"{args}; torch threads {torch.get_num_threads()}, CPUs {len(os.sched_getaffinity(0))}")
    print("before:", cgroup_cpu())
    traj = run_episode(setup.world, ctrl, args.duration, seed=0, realtime=True)
    stop.set()
    print("after: ", cgroup_cpu())
    times["plan"] = ctrl.stats.plan_latencies
    times["planner wait"] = [c[0] for c in ctrl.stats.planner_cycles]
    times["planner cycle"] = [c[2] for c in ctrl.stats.planner_cycles]
    for name, values in times.items():
        ms = np.array(values) * 1e3
        if ms.size:
            print(f"  {name:14s} n={ms.size:5d} mean {ms.mean():7.3f} median {np.median(ms):7.3f} "
                  f"p95 {np.percentile(ms, 95):7.3f} max {ms.max():7.2f} ms")
    print(f"  real-time factor {traj.real_time_factor:.2f}, world most behind {traj.max_lag * 1e3:.1f} ms, "
          f"staleness mean {np.mean(ctrl.stats.staleness) * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
