"""PPO walk pushed left 30 N s at 2 s, RGB and RL (CPU, batched engine), 1.9-3.2 s every 20 ms: the pelvis' y and
yaw, RGB's (and RL's) executed waist-yaw target and the largest 20 ms step of RGB's upper-body targets.
Usage: python push_trace.py [seed]"""
import sys
from dataclasses import replace

import numpy as np

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup
from rgb_warp.geometry import yaw_of
from rgb_warp.tasks import get_task

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
setup = load_setup(policy="ppo", planner=PlannerModelConfig().options())
task = replace(get_task("straight_walk"), duration=3.2)
task = task.with_(pushes=(Push.impulse(2.0, 30.0, "left"),))
names = setup.info.joint_names
upper = [j for j, n in enumerate(names) if "waist" in n or "shoulder" in n or "elbow" in n]
out = {}
for kind in ("rl", "rgb"):
    out[kind] = run_batch(setup, [Episode(task, seed)], kind=kind)[0].trajectory
rgb = out["rgb"]
jumps = np.abs(np.diff(rgb.q_des[:, upper], axis=0)).max(axis=1)  # the largest step-to-step change of a target
print("upper-body joints:", [names[j] for j in upper])
for i in range(int(1.9 / 0.002), int(3.18 / 0.002), 10):
    row = [f"t {rgb.time[i]:.2f}"]
    for kind in ("rl", "rgb"):
        tr = out[kind]
        row.append(f"{kind} y {tr.base_pos[i, 1]:+.3f} yaw {np.degrees(yaw_of(tr.base_quat[i])):+6.1f}")
    row.append(f"rgb waist yaw target {rgb.q_des[i, upper[0]]:+.3f} (rl {out['rl'].q_des[i, upper[0]]:+.3f}), "
               f"largest upper-body target step in 20 ms {jumps[i:i + 10].max():.3f}")
    print(" | ".join(row))
