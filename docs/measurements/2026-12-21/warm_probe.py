"""Probe: a bounded warm start (batched runner). Each plan's mean, the previous plan shifted while the prior's target
holds, keeps its correction to the prior's knots only within WARM_CLIP rad per joint (a trust region), or shrunk by
WARM_DECAY per plan, or (WARM_MIN_ESS, a fraction of N) none where the previous plan's weights had a smaller ESS.
Within one prior period (~7 plans) the warm-started corrections of a pushed robot ran away
(both hip-yaw and the waist-yaw joints to -0.3 rad) while the weights were greedy (ESS 1-5 of 128).
Replaces KnotMPPI.plan_batch for its side effect, then runs a script: python warm_probe.py SCRIPT ARGS..."""
import os
import runpy
import sys

import torch

from rgb_warp.mppi import KnotMPPI

CLIP = float(os.environ.get("WARM_CLIP", "inf"))
DECAY = float(os.environ.get("WARM_DECAY", "1"))
MIN_ESS = float(os.environ.get("WARM_MIN_ESS", "0"))
plan_batch = KnotMPPI.plan_batch


def bounded(self, states, mean, prior_knots, *args, **kw):
    correction = ((mean - prior_knots) * DECAY).clamp(-CLIP, CLIP)
    previous_ess = getattr(self, "_previous_ess", None)
    if MIN_ESS > 0 and previous_ess is not None:
        greedy = previous_ess < MIN_ESS * self.config.num_samples
        correction = torch.where(greedy[:, None, None], 0.0, correction)
    knots, costs, stats = plan_batch(self, states, (prior_knots + correction).contiguous(), prior_knots, *args, **kw)
    self._previous_ess = stats[:, 0].clone()
    return knots, costs, stats


KnotMPPI.plan_batch = bounded
print(f"warm-start probe: WARM_CLIP {CLIP} rad, WARM_DECAY {DECAY}, WARM_MIN_ESS {MIN_ESS}", flush=True)
sys.argv = sys.argv[1:]
runpy.run_path(sys.argv[0], run_name="__main__")
