"""Trace one suite cell, RL and RGB, every `step` s: lateral y (from the start), yaw, world velocity, mean over
seeds; and the cell's lateral RMSE per seed.

    SUITE=full python trace.py ppo straight_walk "left 10 N s @ phase 0.00" 0,1,2 [from until step] [rl,rgb]

A kind after 'rgb' may carry variants joined by '+': 'rgb+noguide' (lateral guidance off), 'rgb+nogate' (recovery
gate off), 'rgb+heading.lookahead=none' (a cost parameter, as --cost-param).
"""
import os
import sys
from dataclasses import replace

import numpy as np
import torch

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig, parse_cost_param
from rgb_warp.factory import load_setup
from rgb_warp.guidance import GuidanceConfig
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.recovery import RecoveryConfig
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.suite import full, pushes, robust

torch.set_num_threads(2)


def main() -> None:
    prior, task_name, push = sys.argv[1:4]
    seeds = [int(s) for s in sys.argv[4].split(",")]
    start, until, step = (float(x) for x in (sys.argv[5:8] + ["1.5", "6", "0.25"][len(sys.argv[5:8]):]))
    kinds = sys.argv[8].split(",") if len(sys.argv) > 8 else ["rl", "rgb"]
    suite = {"robust": robust, "pushes": pushes, "full": full}[os.environ.get("SUITE", "full")](5)
    cases = [c for c in suite if (c.prior, c.task.name) == (prior, task_name) and c.push.startswith(push)
             and c.seed in seeds]
    setup = load_setup(prior, planner=PlannerModelConfig().options())
    for label in kinds:
        kind, *variants = label.split("+")
        rob, tasks = RobustnessConfig(), [c.task for c in cases]
        for v in variants:
            if v == "noguide":
                rob = replace(rob, guidance=GuidanceConfig(gain=0.0))
            elif v == "nogate":
                rob = replace(rob, recovery=RecoveryConfig(speed=0.0))
            else:
                term, param, value = parse_cost_param(v)
                tasks = [t.with_param(term, param, value) for t in tasks]
        results = run_batch(setup, [Episode(t, c.seed) for t, c in zip(tasks, cases)], kind, MPPIConfig(), "mujoco",
                            robustness=rob)
        lateral = [episode_metrics(r.trajectory, c.task)["lateral_rmse"] for r, c in zip(results, cases)]
        print(f"{label}: {cases[0].push}: lateral {np.round(lateral, 3)} mean {np.mean(lateral):.4f}")
        for r in results:
            tr = r.trajectory
            w, x, y, z = tr.base_quat.T
            yaw = np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
            rows = [int(np.argmin(np.abs(tr.time - t))) for t in np.arange(start, until + 1e-9, step)]
            y = tr.base_pos[:, 1] - tr.base_pos[0, 1]
            print("  y  ", " ".join(f"{y[i]:+.2f}" for i in rows), "fell", tr.fall_time)
            print("  yaw", " ".join(f"{yaw[i]:+5.0f}" for i in rows))
            print("  vy ", " ".join(f"{tr.base_lin_vel[i, 1]:+.2f}" for i in rows))
        print("  t  ", " ".join(f"{t:5.2f}" for t in np.arange(start, until + 1e-9, step)))


if __name__ == "__main__":
    main()
