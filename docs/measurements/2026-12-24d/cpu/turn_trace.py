"""PPO's turn (-0.5 rad/s unless RATE) pushed 40 N s from behind at phase 0.625 after 3 s: pure RL, RGB at the
defaults and RGB with the whole correction after the push (blend 1), one seed, every 0.1 s from 2.0 s: yaw and its
reference, yaw rate, tilt, height, the heading-frame velocity, whether the gate is open (*), the executed targets'
largest change over 20 ms. CPU, batched engine. Usage: python turn_trace.py SEED [RATE]"""
import sys

import numpy as np
import torch

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup
from rgb_warp.geometry import yaw_of
from rgb_warp.recovery import RecoveryConfig, RecoveryGate
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.tasks import turn

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
rate = float(sys.argv[2]) if len(sys.argv) > 2 else -0.5
setup = load_setup(policy="ppo", planner=PlannerModelConfig().options())
task = turn(rate).with_(pushes=(Push.impulse(3.0, 40.0, "forward", phase=0.625),))
blend1 = RobustnessConfig(recovery=RecoveryConfig(blend=1.0))
out = {k: run_batch(setup, [Episode(task, seed)], kind=k)[0].trajectory for k in ("rl", "rgb")}
out["blend1"] = run_batch(setup, [Episode(task, seed)], kind="rgb", robustness=blend1)[0].trajectory
for k, tr in out.items():
    print(k, "fell", tr.fell, "at", tr.fall_time)


def tilt(q):
    w, x, y, z = q
    return np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1)))


def gate_open(tr):
    gate = RecoveryGate(RecoveryConfig(), 0.002)
    return [bool(gate.update(float(t), torch.tensor(tr.base_lin_vel[i:i + 1, :2]), torch.tensor(tr.qpos[i:i + 1]))[0])
            for i, t in enumerate(tr.time)]


opened = {k: gate_open(tr) for k, tr in out.items()}
yaw_ref = lambda t: np.degrees(rate * min(max(t - 1.0, 0.0), 3.0))
n = max(len(tr.time) for tr in out.values())
for i in range(int(2.0 / 0.002), n, 50):
    t = i * 0.002
    row = [f"t {t:.2f} ref {yaw_ref(t):+6.1f}"]
    for k, tr in out.items():
        if i >= len(tr.time):
            row.append(f"{k} --")
            continue
        yaw, v = yaw_of(tr.base_quat[i]), tr.base_lin_vel[i]
        rate_now = np.degrees(yaw_of(tr.base_quat[i]) - yaw_of(tr.base_quat[i - 10])) / 0.02
        c, s = np.cos(yaw), np.sin(yaw)
        dq = np.abs(tr.q_des[i] - tr.q_des[i - 10]).max()
        mark = "*" if k != "rl" and opened[k][i] else " "
        row.append(f"{k}{mark} yaw {np.degrees(yaw):+6.1f} rate {rate_now:+6.0f} tilt {tilt(tr.base_quat[i]):4.1f} "
                   f"z {tr.base_pos[i, 2]:.3f} vb {c * v[0] + s * v[1]:+.2f},{-s * v[0] + c * v[1]:+.2f} dq {dq:.2f}")
    print(" | ".join(row))
