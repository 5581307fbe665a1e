"""Where RGB's pelvis spins after the lane push (FastSAC lane -0.1 m, right 20 N s at phase 0.5 after 3 s, seed 1;
CPU, batched engine): yaw, yaw rate and RGB's executed hip-yaw and waist-yaw targets every 20 ms from 3.8 to 4.4 s;
Usage: python spin_trace.py [seed]"""
import sys

import numpy as np

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup
from rgb_warp.geometry import yaw_of
from rgb_warp.tasks import lane_change

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 1
setup = load_setup(policy="fastsac", planner=PlannerModelConfig().options())
task = lane_change(-0.1).with_(pushes=(Push.impulse(3.0, 20.0, "right", phase=0.5),), duration=4.6)
tr = run_batch(setup, [Episode(task, seed)], kind="rgb")[0].trajectory
names = setup.info.joint_names
cols = [j for j, n in enumerate(names) if "yaw" in n]
print("joints:", [names[j] for j in cols])
yaw = np.unwrap([yaw_of(q) for q in tr.base_quat])
for i in range(int(3.8 / 0.002), int(4.4 / 0.002), 10):
    rate = np.degrees(yaw[i + 5] - yaw[i - 5]) / 0.02
    print(f"t {tr.time[i]:.2f} yaw {np.degrees(yaw[i]):+6.1f} rate {rate:+6.0f} deg/s targets "
          + " ".join(f"{tr.q_des[i, j]:+.3f}" for j in cols))
