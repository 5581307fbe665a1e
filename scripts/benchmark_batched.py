#!/usr/bin/env python
"""Batched episodes vs single-episode sync runs: wall time and episodes per hour, side by side in one run.

  python scripts/benchmark_batched.py                                   # GPU: E 1 16 64 256, 11.265 s walks
  python scripts/benchmark_batched.py --sizes 1 4 16 --duration 1 --sequential 2   # this CPU, minutes

Each E: one batch of E straight-walk RGB episodes (seeds 0..E-1) through rgb_warp.batched.run_batch, timed from
its start (worlds, planner and graphs built: included) to its end. Sequential: --sequential single-episode sync
runs (the controller of scripts/run_warp.py --mode sync) timed one by one; E sequential episodes are E times
their mean (measured for E <= --sequential, else extrapolated: the table says which). Writes JSON (--json).
"""
import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import LoopConfig, resolve_backend
from rgb_warp.factory import load_setup, make_controller, planner_options
from rgb_warp.loop import run_task
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.options import positive
from rgb_warp.profiling import environment
from rgb_warp.tasks import get_task


def sequential_walls(setup, task, config, backend, count: int) -> list[float]:
    walls = []
    for seed in range(count):
        start = time.perf_counter()
        controller = make_controller(setup, task, "rgb", replace(config, seed=seed), backend, LoopConfig(mode="sync"))
        run_task(setup.world, controller, task, seed=seed)
        controller.close()
        walls.append(time.perf_counter() - start)
    return walls


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sizes", type=positive(int), nargs="+", default=[1, 16, 64, 256], help="episodes per batch")
    p.add_argument("--duration", type=positive(float), default=None, help="episode length [s] (default the walk's)")
    p.add_argument("--samples", "-N", type=positive(int), default=128)
    p.add_argument("--backend", default="auto", choices=["auto", "mujoco", "warp"])
    p.add_argument("--sequential", type=int, default=2, help="single-episode runs to time (0: none)")
    p.add_argument("--warmup", action="store_true", help="first a 0.1 s batch of the largest E (compiles kernels)")
    p.add_argument("--json", type=Path, default=Path("results/batched_benchmark.json"))
    args = p.parse_args(argv)
    backend = resolve_backend(args.backend)
    setup = load_setup("fastsac", planner=planner_options("fast"))
    task = get_task("straight_walk")
    task = task if args.duration is None else replace(task, duration=args.duration)
    config = MPPIConfig(num_samples=args.samples)
    env = environment()
    print("environment:", env, flush=True)
    if args.warmup:
        run_batch(setup, [Episode(replace(task, duration=0.1), s) for s in range(max(args.sizes))], "rgb", config,
                  backend)
    seq = sequential_walls(setup, task, config, backend, args.sequential) if args.sequential > 0 else []
    per_episode = float(np.mean(seq)) if seq else float("nan")
    if seq:
        print(f"sequential single-episode sync runs: {', '.join(f'{w:.1f}' for w in seq)} s each", flush=True)
    rows = []
    for E in args.sizes:
        if torch.cuda.is_available():
            torch.cuda.synchronize()
        start = time.perf_counter()
        results = run_batch(setup, [Episode(task, s) for s in range(E)], "rgb", config, backend)
        wall = time.perf_counter() - start
        metrics = [episode_metrics(r.trajectory, task) for r in results]
        rows.append({"E": E, "batch_wall_s": wall, "loop_wall_s": results[0].trajectory.wall_time,
                     "episodes_per_hour": E / wall * 3600, "sequential_wall_s": E * per_episode,
                     "sequential_measured": E <= len(seq), "speedup": E * per_episode / wall,
                     "fell": sum(m["fell"] for m in metrics),
                     "lateral_rmse_mean": float(np.mean([m["lateral_rmse"] for m in metrics if not m["fell"]] or
                                                        [np.nan]))})
        r = rows[-1]
        print(f"E {E}: batch {wall:.1f} s ({r['episodes_per_hour']:.0f} episodes/h), sequential "
              f"{r['sequential_wall_s']:.1f} s ({'measured' if r['sequential_measured'] else 'extrapolated'}), "
              f"x{r['speedup']:.1f}; fell {r['fell']}/{E}, lateral RMSE {r['lateral_rmse_mean']:.4f} m", flush=True)
    print(f"\n| E | batch wall [s] | episodes/h | E sequential [s] | speed-up |  (N {args.samples}, {task.duration} s "
          f"walks, {backend} backend, {env.get('gpu', 'CPU')})")
    print("|---|---|---|---|---|")
    for r in rows:
        seq_text = f"{r['sequential_wall_s']:.1f}" + ("" if r["sequential_measured"] else " (extrapolated)")
        print(f"| {r['E']} | {r['batch_wall_s']:.1f} | {r['episodes_per_hour']:.0f} | {seq_text} | "
              f"{r['speedup']:.1f} |")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"environment": env, "samples": args.samples, "duration": task.duration,
                                     "backend": backend, "sequential_walls_s": seq, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
