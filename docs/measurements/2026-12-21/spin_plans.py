"""The plans around RGB's spin after the lane push (FastSAC lane -0.1 m, right 20 N s at phase 0.5 after 3 s; CPU,
episodes engine, sync): per plan from 3.86 to 3.96 s, the ESS, the cost spread and the planner's correction (first
knot minus the prior's target) at the hip-yaw and waist-yaw joints, and the largest one.
Usage: python spin_plans.py [seed]"""
import sys

import numpy as np

from rgb_warp.config import LoopConfig, PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup, make_controller
from rgb_warp.loop import run_task
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.tasks import lane_change

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 1
setup = load_setup(policy="fastsac", planner=PlannerModelConfig().options())
task = lane_change(-0.1).with_(pushes=(Push.impulse(3.0, 20.0, "right", phase=0.5),), duration=4.2)
controller = make_controller(setup, task, "rgb", MPPIConfig(seed=seed), backend="mujoco", loop=LoopConfig(mode="sync"))
names = setup.info.joint_names
cols = [j for j, n in enumerate(names) if n in ("left_hip_yaw_joint", "right_hip_yaw_joint", "waist_yaw_joint")]
make_plan = controller.make_plan


def logged(planner, state, prior_target, *args, **kw):
    applied = make_plan(planner, state, prior_target, *args, **kw)
    plan = applied.plan
    if 3.86 <= plan.t0 <= 3.96:
        correction = plan.knots[0, : len(prior_target)].numpy() - prior_target
        costs = plan.costs.numpy()
        j = int(np.abs(correction).argmax())
        print(f"t {plan.t0:.4f} ess {plan.ess:6.1f} cost min {costs.min():8.4f} median {np.median(costs):8.4f} "
              f"yaw corrections L/R hip, waist " + " ".join(f"{correction[c]:+.3f}" for c in cols)
              + f" largest {names[j]} {correction[j]:+.3f}")
    return applied


controller.make_plan = logged
tr = run_task(setup.world, controller, task, seed=seed)
print("lateral RMSE to 4.2 s", round(episode_metrics(tr, task)["lateral_rmse"], 4))
