"""Command line of scripts/run_warp.py (also installed as `rgb-warp`): experiments, table, JSON, plots."""
from __future__ import annotations

import os

# Offscreen rendering (--video) without a display needs EGL; MuJoCo reads this when it is first imported.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

import argparse  # noqa: E402
import json
import sys
from datetime import datetime
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from rgb_warp.assets import AssetError
from rgb_warp.robot import INTEGRATORS, JACOBIANS
from rgb_warp.experiments import EXPERIMENTS, PAPER_EXPERIMENTS, get_experiment
from rgb_warp.factory import (BACKENDS, PLANNER_MODELS, load_setup, make_controller, planner_metrics, planner_options,
                              resolve_backend)
from rgb_warp.loop import run_episode
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.prior import PolicyFileError

# The paper's reported figures (RGB paper, Sec. IV), for the table.
PAPER = {
    "straight_walk": {
        "rl": {"lateral_rmse": 0.339, "vx_rmse": 0.806, "vy_rmse": 0.046},
        "rgb": {"lateral_rmse": 0.022, "vx_rmse": 0.773, "vy_rmse": 0.021, "update_rate_hz_mean": 280.0},
    },
}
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
    ("update_rate_hz_mean", "update rate mean [Hz]", "{:.0f}"),
    ("update_rate_hz_median", "update rate median [Hz]", "{:.0f}"),
    ("update_rate_hz_p5", "update rate p5 [Hz]", "{:.0f}"),
    ("staleness_ms_mean", "plan staleness mean [ms]", "{:.1f}"),
    ("stale_fraction", "steps on prior (plan too old)", "{:.2f}"),
    ("superseded_plans", "plans dropped (newer one first)", "{}"),
    ("real_time_factor", "real-time factor", "{:.2f}"),
    ("act_ms_p99", "world: controller step p99 [ms]", "{:.2f}"),
    ("act_ms_max", "world: controller step max [ms]", "{:.1f}"),
    ("world_lag_ms_max", "world: most behind wall clock [ms]", "{:.1f}"),
    ("planner_cycle_ms_mean", "planner cycle mean [ms]", "{:.2f}"),
    ("planner_wait_ms_mean", "  waiting for a new state [ms]", "{:.2f}"),
    ("planner_host_ms_mean", "  host work beside the plan [ms]", "{:.2f}"),
    ("wall_time_s", "wall time [s]", "{:.1f}"),
]
QUICK = {"duration": 0.5, "num_samples": 16}


def positive(kind):
    def parse(text):
        value = kind(text)
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        return value

    return parse


def planner_threads_arg(text):
    return text if text == "auto" else positive(int)(text)


def resolve_planner_threads(threads, backend: str, mode: str) -> int:
    """auto: two planners where they pay (measured on an H100: one fast planner 250 Hz, two 450 Hz; on a CPU
    the physics already uses every core)."""
    if threads != "auto":
        return threads
    return 2 if mode == "async" and _warp_on_gpu(backend) else 1


def _warp_on_gpu(backend: str) -> bool:
    return backend == "warp" and torch.cuda.is_available()


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description="RL-guided whole-body MPPI (RGB) on the Unitree G1.")
    p.add_argument("--experiment", default="all", choices=sorted(EXPERIMENTS) + ["all"],
                   help="all: the paper's two (straight_walk, squat)")
    p.add_argument("--controller", default="both", choices=["rl", "rgb", "both"])
    p.add_argument("--compare", action="store_true", help="same as --controller both")
    p.add_argument("--backend", default="auto", choices=BACKENDS, help="auto: warp on a CUDA GPU, else mujoco")
    p.add_argument("--mode", default="auto", choices=["auto", "sync", "async"],
                   help="sync: planner every 1/replan-rate s of simulated time while the world waits "
                        "(deterministic); async: real-time world, planner in its own thread (the paper's "
                        "setting); auto: async with the warp backend on a GPU, else sync")
    p.add_argument("--policy", default="fastsac", help="'fastsac', 'ppo' or a path to an ONNX policy")
    p.add_argument("--seed", "--seeds", dest="seed", type=int, nargs="+", default=[0],
                   help="one or more seeds (start perturbation, planner noise)")
    p.add_argument("--joint-noise", type=float, default=0.02, help="start joint perturbation, ±rad (0: none)")
    p.add_argument("--duration", type=positive(float), help="override the experiments' durations [s]")
    p.add_argument("--num-samples", "-N", type=positive(int), default=128)
    p.add_argument("--horizon", type=positive(float), default=0.02, help="[s]")
    p.add_argument("--knots", type=positive(int), default=2)
    p.add_argument("--interpolation", default="cubic", choices=["zero", "linear", "cubic"])
    p.add_argument("--sigma", type=positive(float), default=0.2)
    p.add_argument("--temperature", "--lambda", dest="temperature", type=positive(float), default=0.01)
    p.add_argument("--temperature-mode", default="absolute", choices=["absolute", "spread"],
                   help="spread: lambda is multiplied by the std of each plan's sample costs")
    p.add_argument("--joints", default="all", help="'all', 'legs' or comma-separated joint names")
    p.add_argument("--planner-model", default="auto", choices=PLANNER_MODELS,
                   help="the planner's model (the world is always the full model). full: the world's physics;"
                        " lean: no frictionloss/tendon limits, 3 foot capsules, Newton 4 it.; fast: lean with only"
                        " the foot-floor contact pairs, dt 0.005; auto (default): fast")
    p.add_argument("--planner-integrator", choices=sorted(INTEGRATORS), help="override the planner model's integrator")
    p.add_argument("--planner-jacobian", choices=sorted(JACOBIANS), help="override the planner model's Jacobian layout")
    p.add_argument("--planner-dt", type=positive(float), help="rollout timestep [s] (default: the world's 0.002)")
    p.add_argument("--replan-rate", type=positive(float), default=280.0, help="sync mode: plans per simulated s")
    p.add_argument("--planner-threads", type=planner_threads_arg, default="auto",
                   help="async mode: planners in their own threads (and CUDA streams), staggered; each plan keeps "
                        "one planner's latency, the update rate grows. auto (default): 2 for the Warp backend on a"
                        " GPU in async mode, else 1")
    p.add_argument("--no-warm-start", action="store_true", help="start every plan from the prior's target")
    p.add_argument("--out", type=Path, help="output folder (default results/<date-time>)")
    p.add_argument("--json", type=Path, help="also write the metrics JSON here")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--video", action="store_true", help="MP4 per episode of the first seed (offscreen, meshes)")
    p.add_argument("--viewer", action="store_true", help="replay each episode in MuJoCo's viewer (needs a display)")
    p.add_argument("--quick", action="store_true",
                   help=f"smoke run: {QUICK['duration']} s episodes, N={QUICK['num_samples']}")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar per episode (default: when on a terminal)")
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
        temperature_mode=args.temperature_mode,
        joints=joints,
        seed=seed,
    )


def resolve_mode(mode: str, backend: str) -> str:
    if mode != "auto":
        return mode
    return "async" if _warp_on_gpu(backend) else "sync"


def run_one(setup, experiment, kind, args, seed):
    config = mppi_config(args, seed) if kind == "rgb" else None
    mode = args.mode if kind == "rgb" else "sync"
    controller = make_controller(setup, experiment, kind, config, args.backend, args.replan_rate,
                                 warm_start=not args.no_warm_start, mode=mode,
                                 planner_threads=args.planner_threads)  # > 1 only in async mode (checked in main)
    duration = args.duration or experiment.duration
    steps = int(round(duration / setup.world.opt.timestep))
    bar = tqdm(total=steps, desc=f"{experiment.name} {kind} seed {seed}", unit="step", leave=False,
               disable=not args.progress, mininterval=0.5)
    progress = lambda i, n: bar.update(i - bar.n)
    try:
        traj = run_episode(setup.world, controller, duration, seed=seed, joint_noise=args.joint_noise,
                           progress=progress, realtime=(mode == "async"))
    finally:
        bar.close()
    metrics = episode_metrics(traj, experiment)
    metrics.update(planner_metrics(controller))
    metrics.update({"controller": kind, "seed": seed, "policy": args.policy, "mode": mode,
                    "wall_time_s": traj.wall_time, "real_time_factor": traj.real_time_factor,
                    "act_ms_p99": float(np.percentile(traj.act_time, 99) * 1e3),
                    "act_ms_max": float(traj.act_time.max() * 1e3)})
    if mode == "async":
        metrics["world_lag_ms_max"] = traj.max_lag * 1e3
    if mode == "async" and traj.real_time_factor < 0.95:
        print(f"  note: this machine could not keep the world in real time (real-time factor "
              f"{traj.real_time_factor:.2f}); async figures are for a slowed-down world")
    return metrics, traj


def show(setup, traj, video_path: Path, args) -> None:
    """--video / --viewer for one episode; a missing GL, display or writer is reported, not fatal."""
    if not (args.video or args.viewer):
        return
    from rgb_warp.render import RenderUnavailable, replay_in_viewer, write_video

    try:
        world = setup.visual_world()
    except (AssetError, FileNotFoundError) as exc:
        print(f"  skipping video/viewer: the meshes are not available ({exc})")
        return
    if args.video:
        try:
            print(f"  video: {write_video(world, traj, video_path)}")
        except RenderUnavailable as exc:
            print(f"  skipping video: {exc}")
    if args.viewer:
        try:
            replay_in_viewer(world, traj)
        except RenderUnavailable as exc:
            print(f"  skipping viewer: {exc}")


def summarise(runs: list[dict]) -> dict:
    """Mean and spread (std, min, max) of every numeric metric over seeds; counts for flags."""
    out = {}
    for key in runs[0]:
        values = [r.get(key) for r in runs]
        if all(isinstance(v, bool) for v in values):
            out[key] = {"count": int(sum(values)), "of": len(values)}
        elif all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            arr = np.array(values, dtype=float)
            out[key] = {"mean": float(arr.mean()), "std": float(arr.std()), "min": float(arr.min()),
                        "max": float(arr.max())}
    return out


def format_cell(summary: dict, key: str, fmt: str) -> str:
    if key not in summary:
        return "-"
    s = summary[key]
    if "count" in s:
        return f"{s['count']}/{s['of']}"
    if fmt == "{}":
        return str(int(round(s["mean"])))
    text = fmt.format(s["mean"])
    return text + (f" ± {fmt.format(s['std']).lstrip('+')}" if s["std"] > 0 else "")


def print_table(experiment: str, columns: dict[str, dict]) -> None:
    paper = PAPER.get(experiment, {})
    headers = list(columns) + [f"paper {k}" for k in columns if k in paper]
    cells = {name: columns[name] for name in columns}
    cells.update({f"paper {k}": {m: {"mean": v, "std": 0.0} for m, v in paper[k].items()}
                  for k in columns if k in paper})
    width = 27
    print(f"\n== {experiment} ==")
    print(f"{'metric':<{width}}" + "".join(f"{n:>22}" for n in headers))
    for key, label, fmt in TABLE_ROWS:
        if all(key not in cells[n] for n in headers):
            continue
        print(f"{label:<{width}}" + "".join(f"{format_cell(cells[n], key, fmt):>22}" for n in headers))


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.joint_noise < 0:
        parser.error("--joint-noise must be >= 0")
    if args.quick:
        args.duration = args.duration or QUICK["duration"]
        args.num_samples = QUICK["num_samples"]
    if args.progress is None:
        args.progress = sys.stderr.isatty()
    try:
        config = mppi_config(args, 0)
        args.backend = resolve_backend(args.backend)
        args.mode = resolve_mode(args.mode, args.backend)
        args.planner_threads = resolve_planner_threads(args.planner_threads, args.backend, args.mode)
        if args.planner_threads > 1 and args.mode != "async":
            raise ValueError(f"--planner-threads {args.planner_threads} needs --mode async (mode is {args.mode})")
        if args.backend == "warp":
            import rgb_warp.backends.warp  # noqa: F401  (fail here, not mid-run, if MuJoCo Warp is missing)
    except (ValueError, ImportError) as exc:
        parser.error(f"invalid option: {exc}")
    try:
        planner_model = planner_options(args.planner_model, args.planner_dt,
                                        integrator=args.planner_integrator, jacobian=args.planner_jacobian)
        setup = load_setup(args.policy, planner=planner_model)
    except (PolicyFileError, AssetError) as exc:
        parser.error(str(exc))
    try:
        config.horizon_steps(setup.planner_model.opt.timestep)
        config.joint_indices(setup.info.joint_names)
    except ValueError as exc:
        parser.error(f"invalid planner option: {exc}")
    experiments = list(PAPER_EXPERIMENTS) if args.experiment == "all" else [args.experiment]
    controllers = ["rl", "rgb"] if (args.compare or args.controller == "both") else [args.controller]
    out = args.out or Path("results") / datetime.now().strftime("%Y%m%d-%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    print(f"backend {args.backend}, mode {args.mode}, policy {args.policy}, seeds {args.seed}, "
          f"N {args.num_samples}, horizon {args.horizon} s, knots {args.knots}, sigma {args.sigma}, "
          f"lambda {args.temperature}" + (f", {args.planner_threads} planner threads" if args.mode == "async" else ""))
    print(f"planner model: {planner_model}")
    results = {"options": {k: str(v) for k, v in vars(args).items()}, "planner_model": str(planner_model),
               "runs": [], "summary": {}, "plots": []}
    for name in experiments:
        experiment = get_experiment(name)
        columns, first_traj = {}, {}
        for kind in controllers:
            runs = []
            for seed in args.seed:
                metrics, traj = run_one(setup, experiment, kind, args, seed)
                runs.append(metrics)
                if seed == args.seed[0]:
                    first_traj[kind] = traj
                    show(setup, traj, out / f"{name}_{kind}.mp4", args)
                print(f"[{name}] {kind} seed {seed}: lateral RMSE {metrics['lateral_rmse']:.4f} m, "
                      f"fell {metrics['fell']}, {metrics['wall_time_s']:.1f} s", flush=True)
            results["runs"].extend(runs)
            columns[kind] = summarise(runs)
            results["summary"][f"{name}/{kind}"] = columns[kind]
        print_table(name, columns)
        if not args.no_plots:
            from rgb_warp.plots import plot_experiment

            results["plots"] += [str(p) for p in plot_experiment(experiment, first_traj, out)]
    text = json.dumps(results, indent=2)
    (out / "results.json").write_text(text)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text)
    print(f"\nresults (JSON, plots of seed {args.seed[0]}) in {out.resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
