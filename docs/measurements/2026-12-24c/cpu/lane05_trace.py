"""FastSAC lane -0.5 m pushed from behind 40 N s at mid-stride after 3 s: RGB at the defaults and with the walking
legs' sigma 0.12 (which fells it in 13 of 16 seeds), every 0.1 s from 2.8 s: pelvis y, height, tilt, yaw, the
heading-frame velocity, whether the gate is open, the executed targets' largest change over 20 ms. CPU, batched
engine. Usage: python lane05_trace.py SEED"""
import sys
from dataclasses import replace

import numpy as np
import torch

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup
from rgb_warp.geometry import yaw_of
from rgb_warp.mppi import MPPIConfig
from rgb_warp.recovery import RecoveryConfig, RecoveryGate
from rgb_warp.tasks import lane_change

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
setup = load_setup(policy="fastsac", planner=PlannerModelConfig().options())
task = lane_change(-0.5, duration=6.0).with_(pushes=(Push.impulse(3.0, 40.0, "forward", phase=0.5),))
variants = {"defaults": MPPIConfig(), "legs0.12": replace(MPPIConfig(), walk_leg_sigma=0.12)}
out = {k: run_batch(setup, [Episode(task, seed)], kind="rgb", planner=c)[0].trajectory for k, c in variants.items()}
for k, tr in out.items():
    print(k, "fell", tr.fell, "at", tr.fall_time)


def tilt(q):
    w, x, y, z = q
    return np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1)))


gates = {}
for k, tr in out.items():
    g = RecoveryGate(RecoveryConfig(), 0.002)
    gates[k] = [bool(g.update(float(t), torch.tensor(tr.base_lin_vel[i:i + 1, :2]), torch.tensor(tr.qpos[i:i + 1]))[0])
                for i, t in enumerate(tr.time)]
n = max(len(tr.time) for tr in out.values())
for i in range(int(2.8 / 0.002), n, 50):
    row = [f"t {i * 0.002:.2f}"]
    for k, tr in out.items():
        if i >= len(tr.time):
            row.append(f"{k} --")
            continue
        yaw, v = yaw_of(tr.base_quat[i]), tr.base_lin_vel[i]
        c, s = np.cos(yaw), np.sin(yaw)
        dq = np.abs(tr.q_des[i] - tr.q_des[i - 10]).max()
        row.append(f"{k}{'*' if gates[k][i] else ' '} y {tr.base_pos[i, 1]:+.3f} z {tr.base_pos[i, 2]:.3f} "
                   f"tilt {tilt(tr.base_quat[i]):4.1f} yaw {np.degrees(yaw):+6.1f} "
                   f"vb {c * v[0] + s * v[1]:+.2f},{-s * v[0] + c * v[1]:+.2f} dq {dq:.2f}")
    print(" | ".join(row))
