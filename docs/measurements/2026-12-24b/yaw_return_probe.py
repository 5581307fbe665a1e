"""Probe (patches the package, not an option): the guided command also turns the prior toward its line, a yaw
rate wz = clip(K (yaw_ref - yaw), +-W) with yaw_ref = -clip(A * (lateral error beyond the deadband), +-MAX), so the
walk itself carries the robot back (PPO's prior hardly follows a lateral command while it recovers). The robust
grid's failing cell (PPO's walk pushed left 30 N s at 2 s), RGB only, batched engine, CPU.
Usage: yaw_return_probe.py K W A MAX [YAW_DEADBAND]; YAW_DEADBAND (default 0.2 m, the heading term's
line guidance): the yaw part acts only this far off the line, so the nominal walk's sway does not turn it."""
import sys
from dataclasses import replace

import numpy as np
import torch

from rgb_warp import guidance, suite
from rgb_warp.batched import runner
from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.costs import beyond_deadband
from rgb_warp.geometry import heading_cos_sin
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig

K, W, A, MAX = (float(x) for x in sys.argv[1:5])
YAW_DEADBAND = float(sys.argv[5]) if len(sys.argv) > 5 else 0.2
original = guidance.guided_commands


def turned(config, command, qpos, line, limits, pushed=None):
    guided = original(config, command, qpos, line, limits, pushed)
    beyond = beyond_deadband(qpos[:, 1] - line.to(qpos.device), YAW_DEADBAND)
    cos, sin = heading_cos_sin(qpos)
    yaw = torch.atan2(sin, cos)
    yaw_ref = -torch.clamp(A * beyond, -MAX, MAX)
    wz = torch.clamp(K * (yaw_ref - yaw), -W, W)
    wz = torch.where(beyond != 0, wz, torch.zeros_like(wz))
    return torch.cat([guided[:, :2], guided[:, 2:] + wz[:, None].to(guided.dtype)], dim=1)


runner.guided_commands = turned
cases = [c for c in suite.robust(5) if c.prior == "ppo" and c.task.name == "straight_walk" and c.push != "none"]
results = run_batch(suite._setup("ppo"), [Episode(c.task, c.seed) for c in cases], "rgb",
                    replace(MPPIConfig(), seed=0))
metrics = [episode_metrics(r.trajectory, c.task) for r, c in zip(results, cases)]
lateral = [m["lateral_rmse"] for m in metrics]
heading = [m["heading_rmse_deg"] for m in metrics]
fell = [r.trajectory.fell for r in results]
print(f"K {K} W {W} A {A} MAX {MAX} yaw deadband {YAW_DEADBAND}: "
      f"lateral RMSE {np.mean(lateral):.4f} "
      f"({' '.join(f'{x:.3f}' for x in lateral)}), heading {np.mean(heading):.2f} deg, fell {sum(fell)} of {len(fell)}",
      flush=True)
