"""Command line of scripts/run_warp.py (also installed as `rgb-warp`): tasks, table, JSON, plots.

Its options are generated from the config tree (rgb_warp.config.RunConfig); `--quick` and `--compare` are
shorthands on top.
"""
from __future__ import annotations

import os

# Offscreen rendering (--video) without a display needs EGL; MuJoCo reads this when it is first imported.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
from dataclasses import asdict, replace  # noqa: E402
from datetime import datetime  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from rgb_warp.assets import AssetError  # noqa: E402
from rgb_warp.config import RunConfig, resolve  # noqa: E402
from rgb_warp.factory import Setup, load_setup, make_controller  # noqa: E402
from rgb_warp.loop import run_task  # noqa: E402
from rgb_warp.metrics import episode_record  # noqa: E402
from rgb_warp.options import add_arguments, from_args, is_number  # noqa: E402
from rgb_warp.prior import PolicyFileError  # noqa: E402
from rgb_warp.tasks import PAPER_UPDATE_RATE_HZ, Task  # noqa: E402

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
    ("target_step_rms", "joint target step RMS / 20 ms [rad]", "{:.4f}"),
    ("height_rmse", "height RMSE [m]", "{:.4f}"),
    ("height_max_err", "height max error [m]", "{:.4f}"),
    ("plans", "plans", "{}"),
    ("recovery_steps", "steps on prior (recovering)", "{}"),
    ("plan_latency_ms_median", "plan latency median [ms]", "{:.1f}"),
    ("plan_latency_ms_p95", "plan latency p95 [ms]", "{:.1f}"),
    ("update_rate_hz_mean", "update rate mean [Hz]", "{:.0f}"),
    ("update_rate_hz_median", "update rate median [Hz]", "{:.0f}"),
    ("update_rate_hz_p5", "update rate p5 [Hz]", "{:.0f}"),
    ("staleness_ms_mean", "plan staleness mean [ms]", "{:.1f}"),
    ("stale_fraction", "steps on prior (plan too old)", "{:.2f}"),
    ("plan_delay_ms_mean", "plan delay mean: state to world [ms]", "{:.1f}"),
    ("predicted_ms_mean", "  start state predicted ahead [ms]", "{:.1f}"),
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


def show(setup, traj, video_path: Path, output) -> None:
    """--video / --viewer for one episode; a missing GL, display or writer is reported, not fatal."""
    if not (output.video or output.viewer):
        return
    from rgb_warp.render import RenderUnavailable, replay_in_viewer, write_video

    try:
        world = setup.visual_world()
    except (AssetError, FileNotFoundError) as exc:
        print(f"  skipping video/viewer: the meshes are not available ({exc})")
        return
    if output.video:
        try:
            print(f"  video: {write_video(world, traj, video_path)}")
        except RenderUnavailable as exc:
            print(f"  skipping video: {exc}")
    if output.viewer:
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
        elif all(is_number(v) for v in values):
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


def print_table(task: Task, columns: dict[str, dict]) -> None:
    paper = task.paper
    headers = list(columns) + [f"paper {k}" for k in columns if k in paper]
    cells = {name: columns[name] for name in columns}
    cells.update({f"paper {k}": {m: {"mean": v, "std": 0.0} for m, v in paper[k].items()}
                  for k in columns if k in paper})
    width = 27
    print(f"\n== {task.name} ==")
    print(f"{'metric':<{width}}" + "".join(f"{n:>22}" for n in headers))
    for key, label, fmt in TABLE_ROWS:
        if all(key not in cells[n] for n in headers):
            continue
        print(f"{label:<{width}}" + "".join(f"{format_cell(cells[n], key, fmt):>22}" for n in headers))


QUICK = {"duration": 0.5, "num_samples": 16}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description="RL-guided whole-body MPPI (RGB) on the Unitree G1.",
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_arguments(p, RunConfig)
    p.add_argument("--compare", action="store_true", help="same as --controller both")
    p.add_argument("--quick", action="store_true",
                   help=f"smoke run: {QUICK['duration']} s episodes, N={QUICK['num_samples']}")
    return p


def parse_config(argv=None) -> RunConfig:
    """The command line as a resolved RunConfig; invalid values are refused (argparse error) before anything runs."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        run = from_args(RunConfig, args)
        if args.compare:
            run = replace(run, controller="both")
        if args.quick:
            run = replace(run, task=replace(run.task, duration=run.task.duration or QUICK["duration"]),
                          planner=replace(run.planner, num_samples=QUICK["num_samples"]))
        run = resolve(run)
        for name in run.task.names():
            run.task.build(name)  # overrides (command, pushes, cost parameters) checked here
        if run.backend == "warp":
            import rgb_warp.backends.warp  # noqa: F401  (fail here, not mid-run, if MuJoCo Warp is missing)
    except (ValueError, ImportError) as exc:
        parser.error(f"invalid option: {exc}")
    return run


def run_one(setup: Setup, task: Task, kind: str, run: RunConfig, seed: int):
    mode = run.loop.mode if kind == "rgb" else "sync"
    controller = make_controller(setup, task, kind, replace(run.planner, seed=seed), run.backend, run.loop,
                                 run.robustness)
    steps = int(round(task.duration / setup.world.opt.timestep))
    bar = tqdm(total=steps, desc=f"{task.name} {kind} seed {seed}", unit="step", leave=False,
               disable=not run.output.progress, mininterval=0.5)
    progress = lambda i, n: bar.update(i - bar.n)
    try:
        traj = run_task(setup.world, controller, task, seed=seed, joint_noise=run.task.joint_noise,
                        progress=progress, realtime=(mode == "async"))
    finally:
        bar.close()
        controller.close()
    metrics = episode_record(traj, task, controller, controller=kind, seed=seed, policy=run.policy, mode=mode)
    if mode == "async":
        metrics["world_lag_ms_max"] = traj.max_lag * 1e3
    if mode == "async" and traj.real_time_factor < 0.95:
        print(f"  note: this machine could not keep the world in real time (real-time factor "
              f"{traj.real_time_factor:.2f}); async figures are for a slowed-down world")
    rate = metrics.get("update_rate_hz_mean", math.inf)
    if mode == "async" and rate < PAPER_UPDATE_RATE_HZ:
        # measured: the same code ran at 405 Hz on one start of a GPU machine and at 150 Hz on another
        print(f"  note: the planners updated at {rate:.0f} Hz, under the paper's {PAPER_UPDATE_RATE_HZ:.0f}: their "
              f"plans act on older states, and tracking is this host's; scripts/diagnose_async.py shows where the "
              f"planner cycle goes; --mode sync gives the host-independent figures")
    return metrics, traj


def run_seeds(setup: Setup, task: Task, kind: str, run: RunConfig) -> list[tuple[dict, object]]:
    """(metrics, trajectory) of each seed: all seeds as one batch with the batched engine (sync), else one
    episode after another."""
    if run.loop.engine != "batched":
        return [run_one(setup, task, kind, run, seed) for seed in run.seeds]
    from rgb_warp.batched.runner import Episode, run_batch

    steps = int(round(task.duration / setup.world.opt.timestep))
    bar = tqdm(total=steps, desc=f"{task.name} {kind} seeds {list(run.seeds)}", unit="step", leave=False,
               disable=not run.output.progress, mininterval=0.5)
    try:
        episodes = run_batch(setup, [Episode(task, seed, run.task.joint_noise) for seed in run.seeds], kind,
                             run.planner, run.backend, replan_rate=run.loop.replan_rate,
                             warm_start=run.loop.warm_start, robustness=run.robustness,
                             progress=lambda i, n: bar.update(i - bar.n))
    finally:
        bar.close()
    return [(episode_record(e.trajectory, task, e, controller=kind, seed=seed, policy=run.policy, mode="sync",
                            **e.labels()), e.trajectory) for seed, e in zip(run.seeds, episodes)]


def main(argv=None) -> int:
    run = parse_config(argv)
    if run.output.progress is None:
        run = replace(run, output=replace(run.output, progress=sys.stderr.isatty()))
    try:
        setup = load_setup(run.policy, planner=run.model.options())
        run.planner.horizon_steps(setup.planner_model.opt.timestep)
        run.planner.joint_indices(setup.info.joint_names)
    except (PolicyFileError, AssetError, ValueError) as exc:
        build_parser().error(str(exc))
    out = run.output.out or Path("results") / datetime.now().strftime("%Y%m%d-%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    p = run.planner
    walking_legs = ""
    if p.walk_leg_sigma is not None:
        growth = f", sigma from {p.walk_leg_full_speed} m/s" if p.walk_leg_full_speed is not None else ""
        walking_legs = f" (legs {p.walk_leg_sigma} while walking{growth})"
    print(f"backend {run.backend}, mode {run.loop.mode}, engine {run.loop.engine}, policy {run.policy}, "
          f"seeds {list(run.seeds)}, "
          f"N {p.num_samples}, horizon {p.horizon} s, knots {p.num_knots}, sigma {p.sigma}"
          + (f" (legs {p.leg_sigma})" if p.leg_sigma is not None else "")
          + walking_legs
          + f", lambda {p.temperature}"
          + (f", {run.loop.planner_threads} planner threads" if run.loop.mode == "async" else ""))
    print(f"planner model: {run.model.options()}")
    results = {"config": asdict(run), "planner_model": str(run.model.options()), "runs": [], "summary": {},
               "plots": []}
    for name in run.task.names():
        task = run.task.build(name)
        columns, first_traj = {}, {}
        for kind in run.controllers():
            runs = []
            for seed, (metrics, traj) in zip(run.seeds, run_seeds(setup, task, kind, run)):
                runs.append(metrics)
                if seed == run.seeds[0]:
                    first_traj[kind] = traj
                    show(setup, traj, out / f"{name}_{kind}.mp4", run.output)
                print(f"[{name}] {kind} seed {seed}: lateral RMSE {metrics['lateral_rmse']:.4f} m, "
                      f"fell {metrics['fell']}, {metrics['wall_time_s']:.1f} s", flush=True)
            results["runs"].extend(runs)
            columns[kind] = summarise(runs)
            results["summary"][f"{name}/{kind}"] = columns[kind]
        print_table(task, columns)
        if run.output.plots:
            from rgb_warp.plots import plot_task

            results["plots"] += [str(path) for path in plot_task(task, first_traj, out)]
    text = json.dumps(results, indent=2, default=str)  # paths and references as text
    (out / "results.json").write_text(text)
    if run.output.json:
        run.output.json.parent.mkdir(parents=True, exist_ok=True)
        run.output.json.write_text(text)
    print(f"\nresults (JSON, plots of seed {run.seeds[0]}) in {out.resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
