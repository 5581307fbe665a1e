"""cell_probe.py (2026-12-15g) with an extra variant alpha=<x>: while the gate is on, the world executes the
prior's target plus x times the planner's correction (written before --recovery-blend existed; blend 0.5 gives the
same lateral RMSE per seed in the FastSAC forward-push cell, checked).

    SUITE=full python blend_probe.py fastsac straight_walk "forward 40 N s @ phase 0.50" alpha=0.5
"""
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-15g"))
import cell_probe as cp  # noqa: E402

from rgb_warp import recovery  # noqa: E402
from rgb_warp.batched import runner  # noqa: E402

ALPHA = [None]
orig_settings, orig_update, orig_apply = cp.settings, recovery.RecoveryGate.update, runner._Loop._apply

def settings(variant):
    rest = []
    for item in variant.split("+"):
        if item.startswith("alpha="):
            ALPHA[0] = float(item.split("=")[1])
        else:
            rest.append(item)
    return orig_settings("+".join(rest) or "default")

def update(self, t, qvel, qpos):
    r = orig_update(self, t, qvel, qpos)
    if ALPHA[0] is None:
        return r
    self.real = r
    return torch.zeros_like(r)

def apply(self, plan, t, q_rl):
    out = orig_apply(self, plan, t, q_rl)
    if ALPHA[0] is None:
        return out
    scale = torch.where(self.gate.real[:, None], ALPHA[0], 1.0).to(out.dtype)
    return q_rl.double() + scale * (out - q_rl.double())

cp.settings, recovery.RecoveryGate.update, runner._Loop._apply = settings, update, apply
if __name__ == "__main__":
    cp.main()
