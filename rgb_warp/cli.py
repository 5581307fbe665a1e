"""Command line of scripts/run_warp.py (also installed as `rgb-warp`)."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from rgb_warp.assets import AssetError
from rgb_warp.experiments import EXPERIMENTS, get_experiment
from rgb_warp.factory import BACKENDS, load_setup, make_controller, planner_metrics
from rgb_warp.loop import run_episode
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.prior import PolicyFileError

# Rows of the printed table: (metric key, label, format)
TABLE_ROWS = [
    ("fell", "fell", "{}"),
    ("final_x", "final x [m]", "{:.3f}"),
    ("final_y", "final y [m]", "{:+.3f}"),
    ("final_yaw_deg", "final yaw [deg]", "{:+.2f}"),
    ("lateral_rmse", "lateral RMSE [m]", "{:.4f}"),
    ("vx_rmse", "vx RMSE [m/s]", "{:.3f}"),
    ("vy_rmse", "vy RMSE [m/s]", "{:.3f}"),
    ("vx_rmse_1s", "vx RMSE 1 s avg [m/s]", "{:.3f}"),
    ("vy_rmse_1s", "vy RMSE 1 s avg [m/s]", "{:.3f}"),
    ("mean_vx", "mean vx [m/s]", "{:.3f}"),
    ("heading_drift_deg", "heading drift [deg]", "{:+.2f}"),
    ("mean_height", "mean pelvis height [m]", "{:.3f}"),
    ("height_rmse", "height RMSE [m]", "{:.4f}"),
    ("height_max_err", "height max error [m]", "{:.4f}"),
    ("plans", "plans", "{}"),
    ("plan_latency_ms_median", "plan latency median [ms]", "{:.1f}"),
    ("plan_latency_ms_p95", "plan latency p95 [ms]", "{:.1f}"),
    ("wall_time_s", "wall time [s]", "{:.1f}"),
]


def positive(kind):
    def parse(text):
        value = kind(text)
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        return value

    return parse


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description="RL-guided whole-body MPPI (RGB) on the Unitree G1.")
    p.add_argument("--experiment", default="straight_walk", choices=sorted(EXPERIMENTS) + ["all"])
    p.add_argument("--controller", default="rgb", choices=["rl", "rgb"])
    p.add_argument("--compare", action="store_true", help="run RL and RGB side by side on the same seeds")
    p.add_argument("--backend", default="auto", choices=BACKENDS)
    p.add_argument("--policy", default="fastsac", help="'fastsac', 'ppo' or a path to an ONNX policy")
    p.add_argument("--seed", type=int, nargs="+", default=[0], help="one or more seeds (start perturbation, noise)")
    p.add_argument("--joint-noise", type=float, default=0.02, help="start joint perturbation, ±rad (0: none)")
    p.add_argument("--duration", type=positive(float), help="override the experiment's duration [s]")
    p.add_argument("--num-samples", "-N", type=positive(int), default=128)
    p.add_argument("--horizon", type=positive(float), default=0.02, help="[s]")
    p.add_argument("--knots", type=positive(int), default=2)
    p.add_argument("--interpolation", default="cubic", choices=["zero", "linear", "cubic"])
    p.add_argument("--sigma", type=positive(float), default=0.2)
    p.add_argument("--temperature", "--lambda", dest="temperature", type=positive(float), default=0.01)
    p.add_argument("--joints", default="all", help="'all', 'legs' or comma-separated joint names")
    p.add_argument("--replan-rate", type=positive(float), default=280.0, help="plans per simulated second")
    p.add_argument("--no-warm-start", action="store_true", help="start every plan from the prior's target")
    p.add_argument("--json", type=Path, help="write the metrics as JSON here")
    return p


def mppi_config(args, seed: int) -> MPPIConfig:
    joints = args.joints if args.joints in ("all", "legs") else [j.strip() for j in args.joints.split(",")]
    return MPPIConfig(
        num_samples=args.num_samples,
        horizon=args.horizon,
        num_knots=args.knots,
        interpolation=args.interpolation,
        sigma=args.sigma,
        temperature=args.temperature,
        joints=joints,
        seed=seed,
    )


def run_one(setup, experiment, kind, args, seed) -> dict:
    config = mppi_config(args, seed) if kind == "rgb" else None
    controller = make_controller(
        setup, experiment, kind, config, args.backend, args.replan_rate, warm_start=not args.no_warm_start
    )
    duration = args.duration or experiment.duration
    start = time.perf_counter()
    traj = run_episode(setup.world, controller, duration, seed=seed, joint_noise=args.joint_noise)
    metrics = episode_metrics(traj, experiment)
    metrics.update(planner_metrics(controller))
    metrics.update({"controller": kind, "seed": seed, "policy": args.policy, "wall_time_s": time.perf_counter() - start})
    return metrics


def summarise(runs: list[dict]) -> dict:
    """Mean and spread (std, min, max) of every numeric metric over seeds."""
    out = {}
    for key in runs[0]:
        values = [r[key] for r in runs]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) and v is not None for v in values):
            arr = np.array(values, dtype=float)
            out[key] = {"mean": float(arr.mean()), "std": float(arr.std()), "min": float(arr.min()), "max": float(arr.max())}
        elif all(isinstance(v, bool) for v in values):
            out[key] = {"count": int(sum(values)), "of": len(values)}
    return out


def format_cell(summary: dict, key: str, fmt: str) -> str:
    if key not in summary:
        return "-"
    s = summary[key]
    if "count" in s:
        return f"{s['count']}/{s['of']}"
    text = fmt.format(s["mean"] if fmt != "{}" else int(round(s["mean"])))
    return text + (f" ± {fmt.format(s['std']).lstrip('+')}" if s["std"] > 0 and fmt != "{}" else "")


def print_table(experiment: str, columns: dict[str, dict]) -> None:
    names = list(columns)
    width = 26
    print(f"\n== {experiment} ==")
    print(f"{'metric':<{width}}" + "".join(f"{n:>24}" for n in names))
    for key, label, fmt in TABLE_ROWS:
        if all(key not in columns[n] for n in names):
            continue
        print(f"{label:<{width}}" + "".join(f"{format_cell(columns[n], key, fmt):>24}" for n in names))


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.joint_noise < 0:
        parser.error("--joint-noise must be >= 0")
    try:
        config = mppi_config(args, 0)
    except ValueError as exc:
        parser.error(f"invalid planner option: {exc}")
    experiments = sorted(EXPERIMENTS) if args.experiment == "all" else [args.experiment]
    controllers = ["rl", "rgb"] if args.compare else [args.controller]
    try:
        setup = load_setup(args.policy)
    except (PolicyFileError, AssetError) as exc:
        parser.error(str(exc))
    try:
        config.horizon_steps(setup.planner_model.opt.timestep)
        config.joint_indices(setup.info.joint_names)
    except ValueError as exc:
        parser.error(f"invalid planner option: {exc}")
    results = {"runs": [], "summary": {}}
    for name in experiments:
        experiment = get_experiment(name)
        columns = {}
        for kind in controllers:
            runs = []
            for seed in args.seed:
                print(f"[{name}] {kind} seed {seed} ...", flush=True)
                runs.append(run_one(setup, experiment, kind, args, seed))
            results["runs"].extend(runs)
            columns[kind] = summarise(runs)
            results["summary"][f"{name}/{kind}"] = columns[kind]
        print_table(name, columns)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
        print(f"\nmetrics written to {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
