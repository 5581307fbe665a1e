"""PPO, walk 6 s, 30 N s push to the left at 2 s, seeds 0-4: RGB with a longer recovery hold (lateral RMSE)."""
from dataclasses import replace

import numpy as np

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup, planner_options
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.recovery import RecoveryConfig
from rgb_warp.tasks import get_task

walk = replace(get_task("straight_walk"), duration=6.0).with_(pushes=(Push.impulse(2.0, 30.0, "left"),))
setup = load_setup("ppo", planner=planner_options("fast"))
episodes = [Episode(walk, s) for s in range(5)]
for hold in (1.0, 2.0):
    runs = run_batch(setup, episodes, "rgb", MPPIConfig(), "mujoco", recovery=RecoveryConfig(hold=hold))
    m = [episode_metrics(r.trajectory, walk) for r in runs]
    print("hold", hold, "lateral", np.mean([x["lateral_rmse"] for x in m]),
          [round(x["lateral_rmse"], 3) for x in m], "fell", sum(x["fell"] for x in m), flush=True)
