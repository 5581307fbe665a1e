"""The straight walk's lateral error split into the gait's sway and the slow drift (metrics.lateral_split), seed 0:
pure RL, RGB in the paper's mode (defaults) and with the prior in the loop (the README's setting)."""
from rgb_warp.config import LoopConfig
from rgb_warp.factory import load_setup, make_controller, planner_options
from rgb_warp.loop import run_task
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.tasks import get_task

setup = load_setup("fastsac", planner=planner_options("fast"))
task = get_task("straight_walk")
in_loop = MPPIConfig(num_samples=32, horizon=0.4, num_knots=3, prior_in_loop=True, command_sigma=0.3, joints="none",
                     ess_target=0, temperature_mode="spread", temperature=0.5)
for name, kind, config in (("RL", "rl", None), ("RGB, paper's mode (defaults)", "rgb", MPPIConfig()),
                           ("RGB, prior in the loop", "rgb", in_loop)):
    controller = make_controller(setup, task, kind, config, backend="mujoco", loop=LoopConfig(mode="sync"))
    m = episode_metrics(run_task(setup.world, controller, task, 0), task)
    controller.close()
    print(f"{name}: lateral RMSE {m['lateral_rmse']:.4f} m of which sway {m['lateral_sway_rmse']:.4f} m"
          f", drift {m['lateral_drift_rmse']:.4f} m (RMSEs; they add in quadrature)", flush=True)
