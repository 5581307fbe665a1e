"""Probe (patches the package, not an option): the guided command also slows the walk while far off the line, vx
scaled by max(FLOOR, 1 - |beyond deadband| / SPAN), so PPO's prior may step sideways more. The robust grid's failing
cell (PPO's walk pushed left 30 N s at 2 s), RGB only, batched engine, CPU. Usage: slow_return_probe.py FLOOR SPAN"""
import sys
from dataclasses import replace

import numpy as np
import torch

from rgb_warp import guidance, suite
from rgb_warp.batched import runner
from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.costs import beyond_deadband
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig

FLOOR, SPAN = float(sys.argv[1]), float(sys.argv[2])
original = guidance.guided_commands


def slowed(config, command, qpos, line, limits, pushed=None):
    guided = original(config, command, qpos, line, limits, pushed)
    beyond = beyond_deadband(qpos[:, 1] - line.to(qpos.device), config.deadband).abs()
    scale = torch.clamp(1.0 - beyond / SPAN, min=FLOOR)
    return torch.cat([guided[:, :1] * scale[:, None].to(guided.dtype), guided[:, 1:]], dim=1)


runner.guided_commands = slowed
cases = [c for c in suite.robust(5) if c.prior == "ppo" and c.task.name == "straight_walk" and c.push != "none"]
results = run_batch(suite._setup("ppo"), [Episode(c.task, c.seed) for c in cases], "rgb",
                    replace(MPPIConfig(), seed=0))
lateral = [episode_metrics(r.trajectory, c.task)["lateral_rmse"] for r, c in zip(results, cases)]
fell = [r.trajectory.fell for r in results]
print(f"floor {FLOOR} span {SPAN}: lateral RMSE {np.mean(lateral):.4f} ({' '.join(f'{x:.3f}' for x in lateral)}), "
      f"fell {sum(fell)} of {len(fell)}", flush=True)
