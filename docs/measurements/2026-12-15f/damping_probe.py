"""Probe: lateral guidance with a damping term on the pelvis' world lateral velocity (beyond the deadband only).

    python damping_probe.py 0.5 ppo straight_walk left   # damping [s], prior, task, push label prefix (robust grid)
"""
import sys

import numpy as np
import torch

from rgb_warp import guidance
from rgb_warp.batched import runner
from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.factory import load_setup
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.suite import pushes, robust

torch.set_num_threads(2)
damping, prior, task_name, push = float(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
suite = pushes(5) if "40" in push or "60" in push else robust(5)
cases = [c for c in suite if (c.prior, c.task.name) == (prior, task_name) and c.push.startswith(push)]
STATE = {}
original_offsets = guidance.command_offsets


def offsets(config, qpos, line):
    off = original_offsets(config, qpos, line)
    beyond = guidance.beyond_deadband(qpos[:, 1] - line, config.deadband)
    vy = STATE["qvel"][:, 1].to(qpos.device, qpos.dtype)
    extra = torch.where(beyond != 0, -damping * vy, torch.zeros_like(vy))
    speed = (off[:, 1] * 0 + extra)  # world lateral extra, rotated like the offset
    w, x, y, z = qpos[:, 3], qpos[:, 4], qpos[:, 5], qpos[:, 6]
    fx, fy = 1 - 2 * (y * y + z * z), 2 * (x * y + w * z)
    n = torch.sqrt(fx * fx + fy * fy).clamp_min(1e-9)
    total_world = -config.gain * beyond
    total_world = (total_world + extra).clamp(-config.max_speed, config.max_speed)
    return torch.stack([fy / n * total_world, fx / n * total_world, torch.zeros_like(speed)], dim=-1)


original_command = runner._Loop._command


def command(self, k, qpos):
    STATE["qvel"] = self.worlds.qvel
    return original_command(self, k, qpos)


guidance.command_offsets = offsets
runner._Loop._command = command
setup = load_setup(prior, planner=PlannerModelConfig().options())
results = run_batch(setup, [Episode(c.task, c.seed) for c in cases], "rgb", MPPIConfig(), "mujoco")
vals = [episode_metrics(r.trajectory, c.task) for r, c in zip(results, cases)]
lat = [v["lateral_rmse"] for v in vals]
peak = [float(np.max(np.abs(r.trajectory.base_pos[:, 1] - r.trajectory.base_pos[0, 1]))) for r in results]
print(f"damping {damping} {prior} {task_name} {push}: lateral {np.round(lat, 3)} mean {np.mean(lat):.4f}; "
      f"peak {np.round(peak, 2)}; fell {[v['fell'] for v in vals]}")
