#!/usr/bin/env python
"""Sweep planner settings on one task: RGB episodes per setting and seed (sync mode), a line of metrics each.

    python scripts/sweep.py --task straight_walk '{"num_samples": 32, "horizon": 0.4, "prior_in_loop": true}' ...
    python scripts/sweep.py '{"sigma": 0.1}' '{"sigma": 0.2}' '{"sigma": 0.3}' --seed 0 1 2 3 4 --ray
Each setting is a JSON object of MPPIConfig fields, or '"rl"' for the prior alone. A setting's seeds run as one
batch (rgb_warp.batched; the prior-in-the-loop mode episode by episode). --ray: each setting a Ray task (with
--backend warp one GPU each, so settings spread over a machine's or a cluster's GPUs). --push adds pushes (and
--duration shortens the task). A last line per setting gives the means over its seeds.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import LoopConfig, TaskConfig
from rgb_warp.factory import load_setup, make_controller, planner_options
from rgb_warp.loop import run_task
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig

KEYS = ("lateral_rmse", "heading_rmse_deg", "vx_rmse", "mean_vx", "height_rmse", "fell")
_SETUPS: dict = {}


def _line(setting, seed, traj, task, planner_stats, wall) -> dict:
    m = episode_metrics(traj, task)
    line = {"setting": setting, "seed": seed, **{k: round(m[k], 4) if isinstance(m[k], float) else m[k]
                                                 for k in KEYS if k in m}}
    if planner_stats is not None:
        line.update(ess_mean=round(float(np.mean(planner_stats.ess)), 1),
                    sigma_scale_mean=round(float(np.mean(planner_stats.sigma_scale)), 2))
    return {**line, "wall_s": round(wall, 1)}


def run_setting(setting, policy: str, task, seeds: list[int], backend: str) -> list[dict]:
    """Every seed of one setting: one batch, or (prior in the loop) one episode after another."""
    if policy not in _SETUPS:
        _SETUPS[policy] = load_setup(policy, planner=planner_options("fast"))
    setup = _SETUPS[policy]
    config = None if setting == "rl" else MPPIConfig(**setting)
    if config is None or not config.prior_in_loop:
        start = time.perf_counter()
        results = run_batch(setup, [Episode(task, s) for s in seeds], "rl" if config is None else "rgb", config,
                            backend)
        wall = time.perf_counter() - start
        return [_line(setting, s, r.trajectory, task, r.planner, wall) for s, r in zip(seeds, results)]
    lines = []
    for seed in seeds:
        controller = make_controller(setup, task, "rgb", MPPIConfig(**{**setting, "seed": seed}), backend,
                                     LoopConfig(mode="sync"))
        start = time.perf_counter()
        try:
            traj = run_task(setup.world, controller, task, seed)
        finally:
            controller.close()
        lines.append(_line(setting, seed, traj, task, controller.planner.stats, time.perf_counter() - start))
    return lines


def summary(setting, lines: list[dict]) -> dict:
    means = {k: round(float(np.mean([line[k] for line in lines])), 4) for k in KEYS if k in lines[0]}
    return {"setting": setting, "seeds": len(lines), "mean": means}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("settings", nargs="+", type=json.loads, help='MPPIConfig fields as JSON objects, or "rl"')
    p.add_argument("--task", default="straight_walk")
    p.add_argument("--policy", default="fastsac")
    p.add_argument("--seed", type=int, nargs="+", default=[0])
    p.add_argument("--backend", default="mujoco", choices=["mujoco", "warp"])
    p.add_argument("--push", nargs="*", default=(), help="as run_warp.py's --push")
    p.add_argument("--duration", type=float)
    p.add_argument("--ray", action="store_true", help="each setting a Ray task (pip install -e \".[cluster]\")")
    p.add_argument("--ray-address", help="a Ray cluster's address")
    args = p.parse_args(argv)
    task = TaskConfig(args.task, pushes=tuple(args.push), duration=args.duration).build(args.task)
    for setting in args.settings:
        if setting != "rl":
            MPPIConfig(**setting)  # refused here, before anything runs
    jobs = [(setting, args.policy, task, list(args.seed), args.backend) for setting in args.settings]
    if args.ray:
        import ray

        if not ray.is_initialized():
            ray.init(address=args.ray_address, include_dashboard=False, log_to_driver=False)
        remote = ray.remote(num_gpus=1.0 if args.backend == "warp" else 0.0)(run_setting)
        outputs = ray.get([remote.remote(*job) for job in jobs])
    else:
        outputs = (run_setting(*job) for job in jobs)
    for setting, lines in zip(args.settings, outputs):
        for line in lines:
            print(json.dumps(line), flush=True)
        print(json.dumps(summary(setting, lines)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
