"""Probe (not product code): scripts/evaluate.py (--workers 1 --engine batched) where, while an episode's prior is
commanded to stand (its command, after the guidance, is zero), a plan whose weighted average improves on its mean
rollout by less than QUIET x lambda is not executed: the world gets the prior's target (the `QUIET` rule of
../2026-12-17d/gd_probe.py, there on every plan).
Usage: QUIET=0.2 python quiet_standing_eval.py <evaluate.py options>"""
import os
import runpy
import sys
from pathlib import Path

import torch

from rgb_warp import mppi

QUIET = float(os.environ.get("QUIET", "0.2"))
plain_plan_batch = mppi.KnotMPPI.plan_batch


def plan_batch_quiet_while_standing(self, states, mean_knots, prior_knots, command, drift=None):
    knots, costs, stats = plain_plan_batch(self, states, mean_knots, prior_knots, command, drift)
    weights = torch.stack([mppi.importance_weights(c, self.config.temperature, self.config.temperature_mode)
                           for c in costs])
    finite = torch.where(torch.isfinite(costs), costs, torch.zeros_like(costs))
    improvement = costs[:, 0] - (weights * finite).sum(1)
    standing = (command == 0).all(dim=-1)
    quiet = standing & (improvement < QUIET * self.config.temperature)
    return torch.where(quiet[:, None, None], prior_knots, knots), costs, stats


mppi.KnotMPPI.plan_batch = plan_batch_quiet_while_standing
print(f"# while standing, the prior alone where a plan improves on its mean by less than {QUIET} x lambda")
sys.argv = ["evaluate.py"] + sys.argv[1:]
runpy.run_path(str(Path(__file__).resolve().parents[3] / "scripts" / "evaluate.py"), run_name="__main__")
