import numpy as np
from rgb_warp.config import LoopConfig
from rgb_warp.factory import load_setup, make_controller, planner_options
from rgb_warp.mppi import MPPIConfig
from rgb_warp.tasks import get_task
from rgb_warp.loop import run_task
setup = load_setup("fastsac", planner=planner_options("fast")); task = get_task("straight_walk")
CL = MPPIConfig(num_samples=32, horizon=0.4, num_knots=3, prior_in_loop=True, command_sigma=0.3, joints="none", ess_target=0, temperature_mode="spread", temperature=0.5)
for name, kind, cfg in (("RL", "rl", None), ("RGB paper mode (defaults)", "rgb", MPPIConfig()), ("RGB prior in the loop (README setting)", "rgb", CL)):
    ctrl = make_controller(setup, task, kind, cfg, backend="mujoco", loop=LoopConfig(mode="sync"))
    traj = run_task(setup.world, ctrl, task, 0); ctrl.close()
    y = traj.base_pos[:, 1]; dt = traj.time[1] - traj.time[0]; w = int(round(1.0 / dt))
    trend = np.convolve(y, np.ones(w) / w, mode="same"); sl = slice(w, len(y) - w)
    print("%s: lateral RMSE %.4f m; sway (y minus its 1 s moving average) RMSE %.4f m; the 1 s average's RMSE %.4f m" % (name, np.sqrt(np.mean((y - y[0])**2)), np.sqrt(np.mean((y - trend)[sl]**2)), np.sqrt(np.mean((trend - y[0])[sl]**2))), flush=True)
