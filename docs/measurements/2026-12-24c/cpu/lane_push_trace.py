"""FastSAC lane -0.3 m pushed left 40 N s at mid-stride after 3 s (the full grid's cell): RGB at the defaults and
at the old guidance (gain 1.5 per s, at most 0.5 m/s), every 0.1 s from 2.9 s: pelvis y and the lane, world vy,
tilt, yaw, the guided lateral speed recomputed from the trajectory, whether the gate reports a push. CPU, batched
engine. Usage: python lane_push_trace.py SEED [SEED ...]"""
import sys

import numpy as np
import torch

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup
from rgb_warp.geometry import yaw_of
from rgb_warp.guidance import GuidanceConfig, command_offsets, lateral_reference
from rgb_warp.recovery import RecoveryConfig, RecoveryGate
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.tasks import lane_change, reference_at

seeds = [int(s) for s in sys.argv[1:]] or [6]
setup = load_setup(policy="fastsac", planner=PlannerModelConfig().options())
task = lane_change(-0.3, duration=6.0).with_(pushes=(Push.impulse(3.0, 40.0, "left", phase=0.5),))
variants = {"defaults": GuidanceConfig(), "old": GuidanceConfig(gain=1.5, max_speed=0.5, pushed_max_speed=0.5)}


def tilt(q):
    w, x, y, z = q
    return np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1)))


for name, guidance in variants.items():
    robustness = RobustnessConfig(guidance=guidance)
    results = run_batch(setup, [Episode(task, s) for s in seeds], kind="rgb", robustness=robustness)
    for seed, res in zip(seeds, results):
        tr = res.trajectory
        print(f"== {name} seed {seed}: fell {tr.fell} at {tr.fall_time}")
        gate = RecoveryGate(RecoveryConfig(), 0.002)
        lines = reference_at(lateral_reference(task), tr.time, float(tr.qpos[0, 1]))
        for i, t in enumerate(tr.time):
            qv, qp = torch.tensor(tr.base_lin_vel[i:i + 1, :2]), torch.tensor(tr.qpos[i:i + 1])
            gate.update(float(t), qv, qp)
            if t < 2.9 or i % 50:
                continue
            pushed = gate.pushed(float(t))
            vy = command_offsets(guidance, qp, torch.tensor([lines[i]], dtype=torch.float64), pushed)[0]
            print(f"t {t:.2f} y {tr.base_pos[i, 1]:+.3f} line {lines[i]:+.2f} vy {tr.base_lin_vel[i, 1]:+.2f} "
                  f"cmd ({float(vy[0]):+.2f},{float(vy[1]):+.2f}) pushed {int(pushed[0])} z {tr.base_pos[i, 2]:.3f} "
                  f"tilt {tilt(tr.base_quat[i]):4.1f} yaw {np.degrees(yaw_of(tr.base_quat[i])):+6.1f}")
