#!/usr/bin/env python
"""Plan latency vs bare graph-replayed physics, for several N and both backends. Prints a table, writes JSON.

  python scripts/profile_throughput.py                   # N in 128..8192 (warp), 128..1024 (mujoco)
  python scripts/profile_throughput.py --quick           # CI-sized
"""
import argparse
import json
import sys
from pathlib import Path

import torch

from rgb_warp.config import PLANNER_MODELS
from rgb_warp.factory import load_setup, planner_options
from rgb_warp.mppi import MPPIConfig
from rgb_warp.profiling import (
    LEVERS,
    count_launches,
    environment,
    kernel_breakdown,
    profile_levers,
    profile_one,
    rollout_overhead,
    walking_state,
)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--samples", type=int, nargs="+", default=[128, 256, 512, 1024, 2048, 4096, 8192])
    p.add_argument("--backends", nargs="+", default=["mujoco", "warp"], choices=["mujoco", "warp"])
    p.add_argument("--max-cpu-samples", type=int, default=1024, help="largest N for the plain-MuJoCo backend")
    p.add_argument("--plans", type=int, default=100)
    p.add_argument("--warmup", type=int, default=10)
    p.add_argument("--quick", action="store_true", help="N 16 and 32, 5 plans: a smoke run")
    p.add_argument("--planner-model", default="full", choices=PLANNER_MODELS)
    p.add_argument("--planner-dt", type=float, help="rollout timestep [s] (default 0.002)")
    p.add_argument("--horizons", type=float, nargs="+", help="plan horizons [s] (default: MPPIConfig's 0.02)")
    p.add_argument("--prior-in-loop", action="store_true",
                   help="closed-loop prior rollouts (the policy inside every rollout; 'physics' stays open loop)")
    p.add_argument("--knots", type=int, default=2, help="H")
    p.add_argument("--overhead", action="store_true", help="also time mujoco.rollout against raw mj_step calls")
    p.add_argument("--levers", nargs="*", metavar="NAME",
                   help="instead: the planner-model levers (all, or those named; see rgb_warp.profiling.LEVERS)"
                        " on the Warp backend, for --samples")
    p.add_argument("--breakdown", action="store_true",
                   help="also time each GPU kernel of one eager horizon (N = first --samples; CUDA only)")
    p.add_argument("--launches", action="store_true",
                   help="instead: count MuJoCo Warp kernel launches per step for the levers (--levers NAMES, default"
                        " all) on Warp's CPU device; no GPU needed, a proxy for small-N GPU latency")
    p.add_argument("--json", type=Path, default=Path("results/throughput.json"))
    args = p.parse_args(argv)
    if args.quick:
        args.samples, args.plans, args.warmup = [16, 32], 5, 1
    env = environment()
    print("environment:", env)
    if args.levers is not None:
        unknown = set(args.levers) - set(LEVERS)
        if unknown:
            p.error(f"unknown levers {sorted(unknown)}; choose from {list(LEVERS)}")
    if args.launches:
        rows = launch_counts(args.levers or list(LEVERS))
        return _write(args.json, {"environment": env, "launches": rows})
    if args.levers is not None:
        rows = profile_levers(args.samples, args.plans, args.warmup, names=args.levers or None)
        print("\n| lever | N | steps | plan median [ms] | p95 | bare physics [ms] | Newton it. (mean/max) | graph |")
        print("|---|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['lever']} | {r['num_samples']} | {r['horizon_steps']} | {r['plan']['median_ms']:.2f} |"
                  f" {r['plan']['p95_ms']:.2f} | {r['physics']['median_ms']:.2f} |"
                  f" {r.get('solver_niter_mean', float('nan')):.1f}/{r.get('solver_niter_max', -1)} | {r['graph']} |")
        return _write(args.json, {"environment": env, "levers": rows})
    setup = load_setup(planner=planner_options(args.planner_model, args.planner_dt))
    if args.breakdown and not torch.cuda.is_available():
        p.error("--breakdown times CUDA kernels: it needs a GPU")
    rows = []
    try:
        configs = [MPPIConfig(horizon=h, num_knots=args.knots, prior_in_loop=args.prior_in_loop)
                   for h in (args.horizons or [MPPIConfig.horizon])]
    except ValueError as exc:
        p.error(str(exc))
    for backend, config in ((b, c) for b in args.backends for c in configs):
        for n in args.samples:
            if backend == "mujoco" and n > args.max_cpu_samples:
                continue
            if backend == "warp" and not torch.cuda.is_available() and n > 64:
                print(f"skipping warp N={n}: Warp's CPU device is for correctness, not speed")
                continue
            for capture in ([True, False] if backend == "warp" and torch.cuda.is_available() else [True]):
                row = profile_one(setup, backend, n, args.plans, args.warmup, config, capture_plan=capture)
                rows.append(row)
                plan = row["plan"]
                print(f"{row['backend']:>7} h={config.horizon:.2f} N={n:>5}  plan {plan['median_ms']:8.2f} ms"
                      f" (mean {plan['mean_ms']:.2f},"
                      f" p95 {row['plan']['p95_ms']:.2f})  physics {row['physics']['median_ms']:8.2f} ms"
                      f"  plan/physics {row['plan_over_physics']:.2f}  {row['steps_per_s']/1e6:.3f} M steps/s"
                      f"  graph={row['graph']}  [{row['device']}]", flush=True)
    print("\n| backend | prior in loop | horizon [s] | N | plan median [ms] | mean | p95 | bare physics [ms] |"
          " plan/physics | M steps/s | graph |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['backend']} | {r['prior_in_loop']} | {r['horizon']:.2f} | {r['num_samples']} |"
              f" {r['plan']['median_ms']:.2f} | {r['plan']['mean_ms']:.2f} |"
              f" {r['plan']['p95_ms']:.2f} | {r['physics']['median_ms']:.2f} | {r['plan_over_physics']:.2f} |"
              f" {r['steps_per_s']/1e6:.3f} | {r['graph']} |")
    result = {"environment": env, "rows": rows}
    if args.breakdown:
        result["kernel_breakdown"] = kernel_breakdown(setup, args.samples[0])
    if args.overhead:
        result["rollout_overhead"] = rollout_overhead(setup)
        print("\nmujoco.rollout vs raw mj_step (N=128, T=10, same noisy targets, best of 5):",
              result["rollout_overhead"])
    return _write(args.json, result)


def launch_counts(names: list[str]) -> list[dict]:
    print("\n| planner model | steps per plan | launches per step: outside the solver loop | per solver iteration |"
          " at the iteration cap (cap) | per plan's physics |")
    print("|---|---|---|---|---|---|")
    rows = []
    for name in names:
        options, _ = LEVERS[name]
        setup = load_setup(planner=options)
        counts = count_launches(setup.planner_model, walking_state(setup))
        steps = MPPIConfig().horizon_steps(setup.planner_model.opt.timestep)
        cap = counts["iterations_cap"]
        print(f"| {name} | {steps} | {counts['outside_solver_loop']} | {counts['per_solver_iteration']} |"
              f" {counts['at_cap']} ({cap}) | {steps * counts['at_cap'] if cap <= 10 else '-'} |", flush=True)
        rows.append({"lever": name, "horizon_steps": steps, **counts})
    return rows


def _write(path: Path, result: dict) -> int:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2))
    print(f"\nwritten to {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
