"""The robust grid's failing cell (PPO's walk pushed left 30 N s at 2 s): how low could RGB's lateral RMSE go by
returning faster? Per seed: RL's and RGB's RMSE, and RGB's with its error set to zero from the push's peak on
(a return that takes no time; the excursion up to the peak kept), and from the push on (no excursion at all)."""
import sys
from dataclasses import replace

import numpy as np

from rgb_warp import suite
from rgb_warp.factory import make_controller
from rgb_warp.loop import run_task
from rgb_warp.mppi import MPPIConfig

seeds = [int(s) for s in sys.argv[1].split(",")] if len(sys.argv) > 1 else [0, 1, 2, 3, 4]
cases = [c for c in suite.robust(5) if c.prior == "ppo" and c.task.name == "straight_walk" and c.push != "none"
         and c.seed in seeds]
rms = lambda e: float(np.sqrt(np.mean(e ** 2)))
for case in cases:
    out = {}
    for kind in ("rl", "rgb"):
        setup = suite._setup(case.prior)
        controller = make_controller(setup, case.task, kind, replace(MPPIConfig(), seed=case.seed), "mujoco",
                                     suite.SYNC)
        traj = run_task(setup.world, controller, case.task, seed=case.seed)
        controller.close()
        t, y = traj.time - traj.time[0], traj.base_pos[:, 1] - traj.base_pos[0, 1]  # the line: the start y
        out[kind] = (t, y)
    t, y = out["rgb"]
    after = t >= 2.0
    peak = np.argmax(np.where(after, y, -np.inf))
    instant_return = np.where(np.arange(len(y)) > peak, 0.0, y)
    no_excursion = np.where(after, 0.0, y)
    print(f"seed {case.seed}: RL {rms(out['rl'][1]):.4f}  RGB {rms(y):.4f}  RGB returning at once from its peak "
          f"(+{y[peak]:.2f} m at {t[peak]:.2f} s) {rms(instant_return):.4f}  RGB without the excursion "
          f"{rms(no_excursion):.4f}", flush=True)
