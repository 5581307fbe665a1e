"""PPO straight walk pushed left 30 N s at 2 s (the robust grid's failing cell): lateral y(t) of RL and RGB."""
import sys
from dataclasses import replace

import numpy as np

from rgb_warp import suite
from rgb_warp.factory import make_controller
from rgb_warp.guidance import GuidanceConfig
from rgb_warp.loop import run_task
from rgb_warp.metrics import episode_record
from rgb_warp.mppi import MPPIConfig
from rgb_warp.robustness import RobustnessConfig

seeds = [int(s) for s in sys.argv[1].split(",")] if len(sys.argv) > 1 else [0]
variants = {"rl": None,
            "g3p05": RobustnessConfig(guidance=GuidanceConfig(gain=3.0, max_speed=1.0, pushed_max_speed=0.5)),
            "g3": RobustnessConfig(guidance=GuidanceConfig(gain=3.0, max_speed=1.0))}
only = sys.argv[2].split(",") if len(sys.argv) > 2 else list(variants)
cases = [c for c in suite.robust(5) if c.prior == "ppo" and c.task.name == "straight_walk" and c.push
         and c.seed in seeds]
times = np.arange(0, 6.01, 0.25)
for case in cases:
    for name in only:
        rob = variants[name]
        kind = "rl" if name == "rl" else "rgb"
        setup = suite._setup(case.prior)
        ctl = make_controller(setup, case.task, kind, replace(MPPIConfig(), seed=case.seed), "mujoco", suite.SYNC,
                              rob)
        traj = run_task(setup.world, ctl, case.task, seed=case.seed)
        rec = episode_record(traj, case.task, ctl)
        ctl.close()
        y = np.interp(times, traj.time - traj.time[0], traj.base_pos[:, 1])
        vy = np.interp(times, traj.time - traj.time[0], traj.base_lin_vel[:, 1])
        print(f"seed {case.seed} {name:6s} lat {rec['lateral_rmse']:.3f} fell {traj.fell} "
              f"y: {' '.join(f'{v:+.2f}' for v in y)}", flush=True)
        print(f"seed {case.seed} {name:6s} vy            {' '.join(f'{v:+.2f}' for v in vy)}", flush=True)
