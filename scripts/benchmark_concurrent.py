#!/usr/bin/env python
"""What running several pushed batches at once buys (rgb_warp.batched.run_concurrently): one batch alone, then K
copies of it at once, each in its own thread and CUDA stream, side by side in one run.

  python scripts/benchmark_concurrent.py                  # GPU: E 64, K 2 4
  python scripts/benchmark_concurrent.py --episodes 1 --duration 0.1 --samples 8 --foresight 0.04 --at-once 2   # CPU

Each batch: E RGB episodes of the straight walk (seeds 0..E-1), all pushed from behind at ``--push-at`` s, so that
the recovery gate opens and every policy step forecasts ``--foresight`` s ahead (the latency-bound part of a
pushed batch). Walls include each batch's first plan, which captures its planning graph; an untimed short batch
compiles first. Speed-up: K x one batch's wall over K batches' wall at once. Writes JSON (--json).
"""
import argparse
import json
import sys
import time
from pathlib import Path

import torch

from rgb_warp.backends.base import with_index
from rgb_warp.batched.concurrent import run_concurrently
from rgb_warp.batched.runner import Episode, prepare_batch
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup, planner_options
from rgb_warp.mppi import MPPIConfig
from rgb_warp.options import positive
from rgb_warp.profiling import environment
from rgb_warp.recovery import RecoveryConfig
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.tasks import get_task


def timed_run(setup, episodes, config, backend, robustness, copies: int, device: torch.device):
    """(wall s, falls per copy) of ``copies`` batches of ``episodes`` run at once, built beforehand (untimed)."""
    batches = [prepare_batch(setup, episodes, "rgb", config, backend, robustness=robustness) for _ in range(copies)]
    if device.type == "cuda":
        torch.cuda.synchronize(device)
    start = time.perf_counter()
    results = run_concurrently(batches)
    wall = time.perf_counter() - start
    return wall, [sum(r.trajectory.fell for r in batch) for batch in results]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=positive(int), default=64, help="episodes per batch")
    p.add_argument("--at-once", type=positive(int), nargs="+", default=[2, 4], help="batches run at once (K)")
    p.add_argument("--duration", type=positive(float), default=1.0, help="episode length [s]")
    p.add_argument("--push-at", type=float, default=0.3, help="when the 40 N s push from behind comes [s]")
    p.add_argument("--foresight", type=positive(float), default=0.5, help="how far each forecast looks ahead [s]")
    p.add_argument("--samples", type=positive(int), default=128, help="MPPI samples per episode")
    p.add_argument("--policy", default="ppo")
    p.add_argument("--json", type=Path, default=Path("results/concurrent_benchmark.json"))
    args = p.parse_args(argv)
    device = with_index(torch.device("cuda" if torch.cuda.is_available() else "cpu"))
    backend = "warp" if device.type == "cuda" else "mujoco"
    setup = load_setup(args.policy, planner=planner_options("fast"))
    config = MPPIConfig(num_samples=args.samples)
    robustness = RobustnessConfig(recovery=RecoveryConfig(foresight=args.foresight))
    walk = get_task("straight_walk").with_(duration=args.duration,
                                           pushes=(Push.impulse(args.push_at, 40.0, "forward"),))
    episodes = [Episode(walk, seed) for seed in range(args.episodes)]
    env = environment()
    print("environment:", env, flush=True)
    timed_run(setup, episodes[:1], config, backend, robustness, 1, device)  # compile and warm up, untimed
    alone, falls_alone = timed_run(setup, episodes, config, backend, robustness, 1, device)
    rows = [{"at_once": 1, "wall_s": alone, "one_at_a_time_s": alone, "speed_up": 1.0, "falls": falls_alone}]
    for k in args.at_once:
        wall, falls = timed_run(setup, episodes, config, backend, robustness, k, device)
        rows.append({"at_once": k, "wall_s": wall, "one_at_a_time_s": k * alone, "speed_up": k * alone / wall,
                     "falls": falls})
    print(f"E = {args.episodes} episodes per batch, {args.duration} s, pushed at {args.push_at} s, forecasts "
          f"{args.foresight} s ahead, N = {args.samples}, on {device}")
    print("| batches K | K one at a time [s] (K x one alone) | K at once [s] | speed-up | falls per batch |")
    print("|---|---|---|---|---|")
    for row in rows:
        print(f"| {row['at_once']} | {row['one_at_a_time_s']:.2f} | {row['wall_s']:.2f} | {row['speed_up']:.2f} | "
              f"{row['falls']} |")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"environment": env, "device": str(device), "episodes": args.episodes,
                                     "duration": args.duration, "foresight": args.foresight,
                                     "samples": args.samples, "rows": rows}, indent=1))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
