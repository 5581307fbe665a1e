"""The robust suite's failing cell (PPO walk pushed left 30 N s at 2 s): RL and RGB every 0.1 s, the pelvis' y, yaw,
world and heading-frame velocity (CPU, batched engine). Usage: python ppo_push_trace.py [seed]"""
import sys

import numpy as np

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup
from rgb_warp.geometry import yaw_of
from rgb_warp.metrics import episode_metrics
from rgb_warp.tasks import get_task

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
setup = load_setup(policy="ppo", planner=PlannerModelConfig().options())
task = get_task("straight_walk").with_(duration=6.0, pushes=(Push.impulse(2.0, 30.0, "left"),))
out = {k: run_batch(setup, [Episode(task, seed)], kind=k)[0].trajectory for k in ("rl", "rgb")}
for k, tr in out.items():
    print(k, "lateral RMSE", round(episode_metrics(tr, task)["lateral_rmse"], 4))
for i in range(int(1.8 / 0.002), len(out["rgb"].time), 50):
    row = [f"t {out['rgb'].time[i]:.2f}"]
    for k, tr in out.items():
        yaw, v = yaw_of(tr.base_quat[i]), tr.base_lin_vel[i]
        c, s = np.cos(yaw), np.sin(yaw)
        row.append(f"{k} y {tr.base_pos[i,1]:+.3f} yaw {np.degrees(yaw):+6.1f} vw {v[0]:+.2f},{v[1]:+.2f} "
                   f"vb {c*v[0]+s*v[1]:+.2f},{-s*v[0]+c*v[1]:+.2f}")
    print(" | ".join(row))
