"""Probe: the heading term plus a penalty on the pelvis' world yaw rate beyond a deadband, RATE_W x (|w_z - wz_cmd| -
RATE_DB)_+^2 (RATE_W relative to the heading term's weight; w_z in rad/s). A 20 ms horizon cannot see the heading a
yaw-joint correction leads to, but it sees the yaw rate it starts. Imported for its side effect (it replaces the
registered 'heading' term); then runs a script given after it: python yaw_rate_probe.py SCRIPT ARGS..."""
import os
import runpy
import sys

import torch

from rgb_warp import costs

RATE_W = float(os.environ.get("RATE_W", "0.01"))
RATE_DB = float(os.environ.get("RATE_DB", "0.5"))
plain_heading = costs.COST_TERMS["heading"]


def world_yaw_rate(qpos: torch.Tensor, qvel: torch.Tensor) -> torch.Tensor:
    """The pelvis' angular velocity about the world z axis (a free joint's qvel[3:6] is in the body frame)."""
    w, x, y, z = qpos[..., 3], qpos[..., 4], qpos[..., 5], qpos[..., 6]
    return (2 * (x * z - w * y) * qvel[..., 3] + 2 * (y * z + w * x) * qvel[..., 4]
            + (1 - 2 * (x * x + y * y)) * qvel[..., 5])


def heading_and_rate(rollout, ctx, **params):
    excess = (world_yaw_rate(rollout.qpos, rollout.qvel) - ctx.command[..., 2:3]).abs() - RATE_DB
    return plain_heading(rollout, ctx, **params) + RATE_W * torch.relu(excess) ** 2


heading_and_rate.__signature__ = __import__("inspect").signature(plain_heading)
costs.COST_TERMS["heading"] = heading_and_rate
print(f"yaw-rate probe: RATE_W {RATE_W}, RATE_DB {RATE_DB} rad/s", flush=True)
sys.argv = sys.argv[1:]
runpy.run_path(sys.argv[0], run_name="__main__")
