"""Probe: the lateral guidance's max speed capped at PUSHED_CAP [m/s] while the robot recovers from a push (the
recovery gate's ``pushed`` window: from the push until noise_hold s after the gate closed), batched engine only.

    PUSHED_CAP=0.5 python pushed_cap_probe.py ../../../scripts/evaluate.py --engine batched ARGS...
"""
import dataclasses
import os
import runpy
import sys

import torch

from rgb_warp.batched import runner
from rgb_warp.guidance import guided_commands

cap = float(os.environ["PUSHED_CAP"])


def capped_command(self, k, qpos):
    if self.guidance is None:
        return self.commands[k]
    config, lines, limits = self.guidance
    qpos = qpos.to(self.device, torch.float64)
    free = guided_commands(config, self.commands[k], qpos, lines[k], limits)
    pushed = self.gate.pushed(k * self.decimation * self.dt)  # the gate's last update (the step before)
    if pushed is None:
        return free
    slow = guided_commands(dataclasses.replace(config, max_speed=min(cap, config.max_speed)), self.commands[k], qpos,
                           lines[k], limits)
    return torch.where(pushed.to(self.device)[:, None], slow, free)


runner._Loop._command = capped_command
print(f"probe: guidance max speed {cap} m/s while pushed")
script = sys.argv[1]
sys.argv = sys.argv[1:]
runpy.run_path(script, run_name="__main__")
