#!/usr/bin/env python
"""Sweep planner settings on one task: one RGB episode per setting (sync mode), a line of metrics each.

    python scripts/sweep.py --task straight_walk '{"num_samples": 32, "horizon": 0.4, "prior_in_loop": true}' ...
Each setting is a JSON object of MPPIConfig fields, or '"rl"' for the prior alone. --push adds pushes (and
--duration shortens the task).
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from rgb_warp.config import LoopConfig, TaskConfig
from rgb_warp.factory import load_setup, make_controller, planner_options
from rgb_warp.loop import run_task
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig

KEYS = ("lateral_rmse", "heading_rmse_deg", "vx_rmse", "mean_vx", "height_rmse", "fell")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("settings", nargs="+", type=json.loads, help='MPPIConfig fields as JSON objects, or "rl"')
    p.add_argument("--task", default="straight_walk")
    p.add_argument("--policy", default="fastsac")
    p.add_argument("--seed", type=int, nargs="+", default=[0])
    p.add_argument("--backend", default="mujoco", choices=["mujoco", "warp"])
    p.add_argument("--push", nargs="*", default=(), help="as run_warp.py's --push")
    p.add_argument("--duration", type=float)
    args = p.parse_args(argv)
    task = TaskConfig(args.task, pushes=tuple(args.push), duration=args.duration).build(args.task)
    setup = load_setup(args.policy, planner=planner_options("fast"))
    for setting, seed in ((s, k) for s in args.settings for k in args.seed):
        if setting == "rl":
            controller = make_controller(setup, task, "rl")
        else:
            config = MPPIConfig(**{**setting, "seed": seed})
            controller = make_controller(setup, task, "rgb", config, args.backend, LoopConfig(mode="sync"))
        start = time.perf_counter()
        try:
            traj = run_task(setup.world, controller, task, seed)
        finally:
            controller.close()
        wall = time.perf_counter() - start
        m = episode_metrics(traj, task)
        line = {"setting": setting, "seed": seed, **{k: round(m[k], 4) if isinstance(m[k], float) else m[k]
                                                      for k in KEYS if k in m}}
        if setting != "rl":
            stats = controller.planner.stats
            line.update(ess_mean=round(float(np.mean(stats.ess)), 1),
                        sigma_scale_mean=round(float(np.mean(stats.sigma_scale)), 2))
        print(json.dumps({**line, "wall_s": round(wall)}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
