"""One episode of a suite's case: the pelvis' x, y and yaw every 0.25 s, with a RobustnessConfig given as a Python
expression and optional cost parameters (CPU, plain MuJoCo, sync mode, the defaults otherwise).

    python docs/measurements/2026-12-25d/cpu/case_probe.py robust ppo straight_walk "left 30" 0 rgb "RobustnessConfig()"
    python docs/measurements/2026-12-25d/cpu/case_probe.py full ppo stand "forward 20" 0 rl
    python docs/measurements/2026-12-25d/cpu/case_probe.py full ppo stand "forward 20" 1 rgb "RobustnessConfig()" \
        lateral_position.drift_lookahead=0
"""
import sys
from dataclasses import replace

import numpy as np
import torch

from rgb_warp import suite
from rgb_warp.config import parse_cost_param
from rgb_warp.costs import base_yaw
from rgb_warp.factory import make_controller
from rgb_warp.guidance import GuidanceConfig  # noqa: F401 (for the expression)
from rgb_warp.loop import run_task
from rgb_warp.mppi import MPPIConfig
from rgb_warp.recovery import RecoveryConfig  # noqa: F401 (for the expression)
from rgb_warp.robustness import RobustnessConfig

grid, prior, task, push, seed, kind = *sys.argv[1:5], int(sys.argv[5]), sys.argv[6]
robustness = eval(sys.argv[7]) if len(sys.argv) > 7 else RobustnessConfig()
case = next(c for c in suite.SUITES[grid]() if c.prior == prior and c.task.name == task and c.push.startswith(push)
            and c.seed == seed)
for text in sys.argv[8:]:  # term.param=value, as evaluate.py's --cost-param
    case = replace(case, task=case.task.with_param(*parse_cost_param(text)))
setup = suite._setup(prior)
controller = make_controller(setup, case.task, kind, replace(MPPIConfig(), seed=seed), "mujoco", suite.SYNC,
                             robustness)
traj = run_task(setup.world, controller, case.task, seed=seed)
yaw = np.degrees(base_yaw(torch.as_tensor(traj.qpos)).numpy())
print(case.prior, case.task.name, case.push, "seed", seed, kind)
for t in np.arange(0, case.task.duration, 0.25):
    i = min(int(round(t / 0.002)), len(yaw) - 1)
    print(f"{t:5.2f} x {traj.base_pos[i, 0]:+.3f} y {traj.base_pos[i, 1]:+.3f} yaw {yaw[i]:+6.1f} "
          f"vy {traj.base_lin_vel[i, 1]:+.2f}")
peak = yaw[np.argmax(np.abs(yaw))]
print(f"lateral RMSE {np.sqrt(np.mean(traj.base_pos[:, 1] ** 2)):.4f} m, peak yaw {peak:+.1f} deg, fell {traj.fell}")
