"""The robust grid's failing cell (PPO, straight walk, 30 N s to the left at 2 s): one episode's pelvis y and yaw
every 0.25 s, with a RobustnessConfig given as a Python expression.

    python docs/measurements/2026-12-25d/cpu/pushed_walk_probe.py rgb 0 "RobustnessConfig()"
    python docs/measurements/2026-12-25d/cpu/pushed_walk_probe.py rl 0
"""
import sys
from dataclasses import replace

import numpy as np
import torch

from rgb_warp import suite
from rgb_warp.costs import base_yaw
from rgb_warp.factory import make_controller
from rgb_warp.guidance import GuidanceConfig  # noqa: F401 (for the expression)
from rgb_warp.loop import run_task
from rgb_warp.mppi import MPPIConfig
from rgb_warp.recovery import RecoveryConfig  # noqa: F401 (for the expression)
from rgb_warp.robustness import RobustnessConfig

kind, seed = sys.argv[1], int(sys.argv[2])
robustness = eval(sys.argv[3]) if len(sys.argv) > 3 else RobustnessConfig()
case = next(c for c in suite.robust() if c.prior == "ppo" and c.task.name == "straight_walk" and c.push != "none"
            and c.seed == seed)
setup = suite._setup("ppo")
controller = make_controller(setup, case.task, kind, replace(MPPIConfig(), seed=seed), "mujoco", suite.SYNC,
                             robustness)
traj = run_task(setup.world, controller, case.task, seed=seed)
yaw = np.degrees(base_yaw(torch.as_tensor(traj.qpos)).numpy())
for t in np.arange(0, 6.0, 0.25):
    i = int(round(t / 0.002))
    print(f"{t:5.2f} y {traj.base_pos[i, 1]:+.3f} yaw {yaw[i]:+6.1f} vy {traj.base_lin_vel[i, 1]:+.2f}")
print(f"lateral RMSE {np.sqrt(np.mean(traj.base_pos[:, 1] ** 2)):.4f} m, peak yaw {yaw.min():+.1f} deg")
