"""../2026-12-17d/gd_probe.py (every probe variant) with the planners' drift velocity (CostContext.drift, the recovery
gate's running average, which the lateral term's drift_lookahead multiplies) changed:
DRIFT_CLAMP=<m/s>: each component bounded to +-<m/s>; DRIFT_GATE=<s>: zero from a gate opening until <s> after it
closes (a push's velocity is not a drift).

    DRIFT_CLAMP=0.3 SUITE=full python drift_probe.py ppo straight_walk "right 40 N s @ phase 0.00" default 0,1 --cell
"""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-17d"))
import gd_probe  # noqa: E402
import torch  # noqa: E402

from rgb_warp.batched import runner  # noqa: E402

CLAMP = float(os.environ.get("DRIFT_CLAMP", "inf"))
GATE = os.environ.get("DRIFT_GATE")
plain_plan = runner._Loop._plan


def plan_with_drift(self, t, q_rl, generation, command, latest):
    average = self.gate.average
    drift = average.clamp(-CLAMP, CLAMP)
    if GATE is not None and self.gate.until is not None:
        after_push = (t <= self.gate.until + float(GATE) + 1e-9).to(drift.device)
        drift = torch.where(after_push[:, None], torch.zeros_like(drift), drift)
    self.gate.average = drift
    try:
        return plain_plan(self, t, q_rl, generation, command, latest)
    finally:
        self.gate.average = average


runner._Loop._plan = plan_with_drift
print(f"# drift clamped to +-{CLAMP} m/s; zero until {GATE} s after the gate closes")
if __name__ == "__main__":
    gd_probe.probe.diag.main()
