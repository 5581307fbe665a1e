import numpy as np, sys
from dataclasses import replace
from rgb_warp.factory import load_setup, planner_options
from rgb_warp.mppi import MPPIConfig
from rgb_warp.tasks import get_task
from rgb_warp.disturbances import Push
from rgb_warp.batched.runner import run_batch, Episode
from rgb_warp.metrics import episode_metrics
from rgb_warp.recovery import RecoveryConfig
walk = replace(get_task("straight_walk"), duration=6.0).with_(pushes=(Push.impulse(2.0, 30.0, "left"),))
setup = load_setup("ppo", planner=planner_options("fast"))
eps = [Episode(walk, s) for s in range(5)]
for hold in (1.0, 2.0):
    res = run_batch(setup, eps, "rgb", MPPIConfig(), "mujoco", recovery=RecoveryConfig(hold=hold))
    m = [episode_metrics(r.trajectory, walk) for r in res]
    print("hold", hold, "lateral", np.mean([x["lateral_rmse"] for x in m]), [round(x["lateral_rmse"], 3) for x in m], "fell", sum(x["fell"] for x in m), flush=True)
