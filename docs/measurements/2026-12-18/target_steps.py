"""How much the executed joint targets change per policy period (20 ms), RL and RGB, on the undisturbed 6 s walk
(seed 0, CPU, batched engine), from 1 s on: RMS over time and joints, legs and the upper body apart, and the
largest step. Usage: python target_steps.py <policy>"""
import sys
from dataclasses import replace

import numpy as np

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.factory import load_setup
from rgb_warp.metrics import target_step_rms
from rgb_warp.tasks import get_task

policy = sys.argv[1] if len(sys.argv) > 1 else "ppo"
setup = load_setup(policy=policy, planner=PlannerModelConfig().options())
task = replace(get_task("straight_walk"), duration=6.0)
names = setup.info.joint_names
legs = np.array(["hip" in n or "knee" in n or "ankle" in n for n in names])
for kind in ("rl", "rgb"):
    tr = run_batch(setup, [Episode(task, 0)], kind=kind)[0].trajectory
    q = tr.q_des[int(1.0 / 0.002):]  # from 1 s on; target_step_rms takes every 20 ms
    largest = np.abs(np.diff(q[::10], axis=0)).max()
    print(f"{policy} {kind}: 20 ms target step RMS legs {target_step_rms(q[:, legs], 0.002):.4f} rad, upper body "
          f"{target_step_rms(q[:, ~legs], 0.002):.4f} rad, largest {largest:.3f} rad")
