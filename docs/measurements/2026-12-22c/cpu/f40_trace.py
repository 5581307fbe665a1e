"""FastSAC slow walk pushed forward 40 N s at mid-stride after 3 s: RL and RGB every 0.1 s from 2.9 s (CPU, batched
engine): pelvis y, yaw, heading-frame velocity, height, tilt, and whether the recovery gate is open (recomputed from
the trajectory). Usage: python f40_trace.py [seed]"""
import sys

import numpy as np
import torch

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup
from rgb_warp.geometry import yaw_of
from rgb_warp.metrics import episode_metrics
from rgb_warp.recovery import RecoveryConfig, RecoveryGate
from rgb_warp.tasks import get_task

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
setup = load_setup(policy="fastsac", planner=PlannerModelConfig().options())
task = get_task("slow_walk").with_(duration=6.0, pushes=(Push.impulse(3.0, 40.0, "forward", phase=0.5),))
out = {k: run_batch(setup, [Episode(task, seed)], kind=k)[0].trajectory for k in ("rl", "rgb")}
gates = {}
for k, tr in out.items():
    print(k, "fell", tr.fall_time, "lateral RMSE", round(episode_metrics(tr, task)["lateral_rmse"], 4))
    g = RecoveryGate(RecoveryConfig(), 0.002)
    qv = torch.tensor(tr.base_lin_vel[:, None, :2])
    qp = torch.tensor(tr.qpos[:, None, :])
    gates[k] = [bool(g.update(float(t), qv[i], qp[i])[0]) for i, t in enumerate(tr.time)]


def tilt(q):
    w, x, y, z = q
    return np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1)))


n = max(len(tr.time) for tr in out.values())
for i in range(int(2.9 / 0.002), n, 50):
    row = [f"t {i*0.002:.2f}"]
    for k, tr in out.items():
        if i >= len(tr.time):
            row.append(f"{k} --")
            continue
        yaw, v = yaw_of(tr.base_quat[i]), tr.base_lin_vel[i]
        c, s = np.cos(yaw), np.sin(yaw)
        dq = np.abs(tr.q_des[i] - tr.q_des[i - 10]).max()
        row.append(f"{k}{'*' if gates[k][i] else ' '} y {tr.base_pos[i,1]:+.3f} z {tr.base_pos[i,2]:.3f} "
                   f"yaw {np.degrees(yaw):+6.1f} tilt {tilt(tr.base_quat[i]):4.1f} "
                   f"vb {c*v[0]+s*v[1]:+.2f},{-s*v[0]+c*v[1]:+.2f} dq {dq:.2f}")
    print(" | ".join(row))
