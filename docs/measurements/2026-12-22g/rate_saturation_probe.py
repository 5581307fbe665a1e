"""Probe: the heading term's yaw-rate penalty saturated (pseudo-Huber, scale RATE_SAT [rad/s] of the excess rate):
quadratic for a weave's small excess, linear for a spin's large one.

    RATE_SAT=0.25 python rate_saturation_probe.py ../../../scripts/evaluate.py ARGS...
"""
import inspect
import os
import runpy
import sys

import torch

from rgb_warp import costs

scale = float(os.environ["RATE_SAT"])
plain_heading = costs.COST_TERMS["heading"]
check = costs.COST_CHECKS["heading"]


def heading_rate_saturated(rollout, ctx, max_rate=costs.MAX_YAW_RATE, rate_weight=costs.YAW_RATE_WEIGHT,
                           rate_after_push=False, **params):
    cost = plain_heading(rollout, ctx, max_rate=None, **params)
    if max_rate is None or rate_weight == 0:
        return cost
    excess = (costs.world_yaw_rate(rollout.qpos, rollout.qvel) - ctx.command[..., 2:3]).abs() - max_rate
    penalty = rate_weight * costs.saturated(torch.relu(excess) ** 2, scale)
    if rate_after_push:
        penalty = torch.where(ctx.pushed > 0, penalty, torch.zeros_like(penalty))
    return cost + penalty


heading_rate_saturated.__signature__ = inspect.signature(plain_heading)  # the same parameters
costs.register("heading", replace=True, check=check)(heading_rate_saturated)
print(f"probe: the yaw-rate penalty saturated at {scale} rad/s")
script = sys.argv[1]
sys.argv = sys.argv[1:]
runpy.run_path(script, run_name="__main__")
