"""Probe a suite cell with any recovery option set (2026-12-15h's diag.py, with every `RecoveryConfig` field as a
variant key), plus memory=<s>: an opening of the gate within <s> of its last closing keeps the earlier opening's
blend where that is larger (not kept in the package, see README.md):

    SUITE=full python probe.py fastsac lane_change_-0.30 "forward 40 N s @ phase 0.50" memory=0.5 --cell
"""
import sys
from dataclasses import fields, replace
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-15h"))
import diag  # noqa: E402

from rgb_warp import recovery  # noqa: E402
from rgb_warp.recovery import RecoveryConfig, heading_components  # noqa: E402

plain_settings = diag.settings
OURS = {f.name: type(f.default) for f in fields(RecoveryConfig)} | {"on": str}
MEMORY = {"s": 0.0}


def update_with_memory(self, t, qvel, qpos):
    """RecoveryGate.update (blend_on 'forward', axis 'all') with the memory rule."""
    velocity = qvel[:, 0:2]
    if self.average is None:
        self.average = velocity.clone()
        self.until = torch.full(velocity.shape[:1], -float("inf"), dtype=torch.float64, device=velocity.device)
        self.share = torch.full(velocity.shape[:1], self.config.blend, dtype=torch.float64, device=velocity.device)
    jump = velocity - self.average
    forward, lateral = heading_components(jump, qpos.to(jump.dtype))
    disturbed = torch.linalg.vector_norm(jump, dim=1) > self.config.speed
    opening = disturbed & (t > self.until + 1e-9)
    share = torch.where((forward > lateral.abs())[:, 0], self.config.blend, 0.0).double()
    continued = t <= self.until + MEMORY["s"] + 1e-9
    share = torch.where(continued, torch.maximum(share, self.share), share)
    self.share = torch.where(opening, share, self.share)
    self.until = torch.where(disturbed, t + self.config.hold, self.until)
    self.average = self.average + (self.dt / self.config.time_constant) * (velocity - self.average)
    return t <= self.until + 1e-9


def settings(variant: str):
    items = [v.partition("=") for v in variant.split("+")]
    if any(k == "memory" for k, _, _ in items):
        MEMORY["s"] = float(next(v for k, _, v in items if k == "memory"))
        diag.plain_update = update_with_memory  # diag's logging wrapper calls this one
        if recovery.RecoveryGate.update is not diag.logged_update:  # --cell: no trace logging
            recovery.RecoveryGate.update = update_with_memory
        items = [i for i in items if i[0] != "memory"]
    mine = [(k, v) for k, _, v in items if k in OURS and k not in ("blend", "clip", "on")]
    kind, rob, planner = plain_settings("+".join(k + s + v for k, s, v in items if (k, v) not in mine) or "default")
    for key, value in mine:
        rob = replace(rob, recovery=replace(rob.recovery, **{key: OURS[key](value)}))
    return kind, rob, planner


diag.settings = settings
if __name__ == "__main__":
    diag.main()
