#!/usr/bin/env python
"""What one forecast of the foresight after a push costs (rgb_warp.foresight.BatchForesight.falls): a batch of E
episodes forecasts 2E worlds (with the plan, the prior alone) ``--seconds`` ahead at every policy step while a
push is being recovered from; side by side in one run per E: one physics step of the batch's E worlds, one forecast
on the world's model and one on the planner's (its own timestep).

  python scripts/benchmark_foresight.py                         # GPU: E 64 256 1024, 2 s forecasts
  python scripts/benchmark_foresight.py --sizes 2 --seconds 0.1 --repeats 1   # this CPU, seconds

The forecasts start from seeded standing starts walking at (1, 0, 0) (the prior alone: what they cost does not
depend on who acts); each is timed to its end (a device sync), the first of each kind after one untimed forecast
(compiles and warms up). Writes JSON (--json).
"""
import argparse
import json
import sys
import time
from pathlib import Path

import torch

from rgb_warp.backends.base import with_index
from rgb_warp.batched.runner import engine_worlds, make_foresight
from rgb_warp.factory import load_setup, planner_options
from rgb_warp.loop import perturbed_start
from rgb_warp.options import positive
from rgb_warp.prior import BatchGaitClock
from rgb_warp.profiling import environment
from rgb_warp.recovery import FORESIGHT_MODELS
from rgb_warp.rollout_prior import RolloutPrior


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def timed(fn, device: torch.device, repeats: int) -> float:
    """Mean wall seconds of fn() over ``repeats`` calls, after one untimed call."""
    fn()
    _sync(device)
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    _sync(device)
    return (time.perf_counter() - start) / repeats


def measure(setup, E: int, seconds: float, repeats: int, device: torch.device) -> dict:
    starts = [perturbed_start(setup.world, seed, 0.02) for seed in range(E)]
    engine = "warp" if device.type == "cuda" else "mujoco"
    worlds = engine_worlds(engine, setup.world, starts, [()] * E, device)
    prior = RolloutPrior(setup.policy, setup.info.q_default, E, device, row_by_row=device.type == "cpu")
    clock = BatchGaitClock(E, device)
    command = torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64, device=device).repeat(E, 1)
    phase = clock.update(command)
    q_rl = prior.targets(worlds.qpos.to(device, torch.float32), worlds.qvel.to(device, torch.float32),
                         command.float(), phase.float()).double()
    alive = torch.ones(E, dtype=torch.bool, device=worlds.device)
    row = {"episodes": E, "forecast_worlds": 2 * E, "seconds_ahead": seconds,
           "world_step_s": timed(lambda: worlds.step(q_rl.to(worlds.device), alive), device, 50)}
    for which in FORESIGHT_MODELS:
        foresight = make_foresight(engine, setup, starts, seconds, which, device)
        forecast = lambda: foresight.falls(worlds, alive.to(device), prior, clock, torch.cat([q_rl, q_rl]),
                                           lambda ahead, q: q.double(), lambda k, qpos: command.repeat(2, 1))
        wall = timed(forecast, device, repeats)
        row[f"forecast_{which}_s"], row[f"forecast_{which}_steps"] = wall, foresight.steps
        row[f"forecast_{which}_per_step_ms"] = 1e3 * wall / foresight.steps
    return row


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sizes", type=positive(int), nargs="+", default=[64, 256, 1024], help="episodes per batch")
    p.add_argument("--seconds", type=positive(float), default=2.0, help="how far each forecast looks ahead [s]")
    p.add_argument("--repeats", type=positive(int), default=3, help="timed forecasts per kind")
    p.add_argument("--policy", default="ppo")
    p.add_argument("--json", type=Path, default=Path("results/foresight_benchmark.json"))
    args = p.parse_args(argv)
    device = with_index(torch.device("cuda" if torch.cuda.is_available() else "cpu"))
    setup = load_setup(args.policy, planner=planner_options("fast"))
    env = environment()
    print("environment:", env, flush=True)
    rows = []
    print("| E | forecast worlds | world step [ms] | forecast, world's model [s] (per step [ms]) | "
          "forecast, planner's model [s] (per step [ms]) | planner's / world's |")
    print("|---|---|---|---|---|---|")
    for E in args.sizes:
        row = measure(setup, E, args.seconds, args.repeats, device)
        rows.append(row)
        print(f"| {E} | {2 * E} | {1e3 * row['world_step_s']:.3f} | {row['forecast_world_s']:.3f} "
              f"({row['forecast_world_per_step_ms']:.3f}) | {row['forecast_planner_s']:.3f} "
              f"({row['forecast_planner_per_step_ms']:.3f}) | "
              f"{row['forecast_planner_s'] / row['forecast_world_s']:.2f} |", flush=True)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"environment": env, "device": str(device), "rows": rows}, indent=1))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
