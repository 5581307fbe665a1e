"""Probe: after a push, the whole planner correction while the pelvis spins. Patches the batched runner's
recovery gate: while the gate is open and the pelvis' yaw rate (qvel[5], body frame, averaged over 20 ms) is more
than SPIN rad/s off its running average, the gate's share becomes 1 until the gate closes. MODE 'behind': only gates
a push from behind opened (share > 0); 'all': every gate; 'live': as 'behind', the share 1 only while spinning (not
latched). Prints, per episode, the largest deviation before 3 s (before the suite's pushes), while the gate is open,
and when the share became 1. WINDOW (env, s; default inf): only within this long after the gate opened.
Usage: [WINDOW=0.2] python spin_probe.py SPIN MODE -- <scripts/evaluate.py arguments>"""
import math
import os
import runpy
import sys

import torch

import rgb_warp.batched.runner as runner
from rgb_warp.recovery import RecoveryGate

spin, mode = float(sys.argv[1]), sys.argv[2]
window = float(os.environ.get("WINDOW", math.inf))
assert sys.argv[3] == "--" and mode in ("behind", "all", "live")


class SpinGate(RecoveryGate):
    def reset(self):
        super().reset()
        self.wz_average = None

    def update(self, t, qvel, qpos):
        if mode == "live" and getattr(self, "base_share", None) is not None and t > 0.0:
            self.share = self.base_share
        recovering = super().update(t, qvel, qpos)
        self.base_share = self.share.clone()
        if getattr(self, "wz_average", None) is None or t == 0.0:
            self.wz = qvel[:, 5].clone()
            self.wz_average = self.wz.clone()
            self.dev_closed = torch.zeros_like(self.wz)
            self.dev_open = torch.zeros_like(self.wz)
            self.latched_at = torch.full_like(self.wz, -1.0)
            self.opened_at = torch.full_like(self.wz, -math.inf)
            self.was_open = torch.zeros_like(self.wz, dtype=torch.bool)
        self.opened_at = torch.where(recovering & ~self.was_open, t, self.opened_at)
        self.was_open = recovering
        self.wz = self.wz + (self.dt / 0.02) * (qvel[:, 5] - self.wz)
        wz = self.wz
        deviation = (wz - self.wz_average).abs()
        self.wz_average = self.wz_average + (self.dt / self.config.time_constant) * (wz - self.wz_average)
        before = recovering | (t >= 3.0)
        self.dev_closed = torch.where(before, self.dev_closed, torch.maximum(self.dev_closed, deviation))
        self.dev_open = torch.where(recovering, torch.maximum(self.dev_open, deviation), self.dev_open)
        spinning = recovering & (deviation > spin) & (t - self.opened_at <= window)
        if mode != "all":
            spinning = spinning & (self.share > 0)
        self.latched_at = torch.where(spinning & (self.share < 1), t, self.latched_at)
        self.share = torch.where(spinning, torch.ones_like(self.share), self.share)
        if abs(t - 5.9) < 1e-6:
            print(f"[spin] closed max {[round(v, 2) for v in self.dev_closed.tolist()]} "
                  f"open max {[round(v, 2) for v in self.dev_open.tolist()]} "
                  f"latched at {[round(v, 3) for v in self.latched_at.tolist()]} "
                  f"opened at {[round(v, 3) for v in self.opened_at.tolist()]}", flush=True)
        return recovering


runner.RecoveryGate = SpinGate
sys.argv = ["evaluate.py", *sys.argv[4:]]
runpy.run_path("/work/main/scripts/evaluate.py", run_name="__main__")
