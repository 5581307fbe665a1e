"""A probe, not an option: the MPPI update's step scaled by ALPHA (mean + ALPHA sum_n w_n eps_n). Within one prior
target the plans warm-start from the last one, so each plan's weighted noise adds to the correction until the next
prior target resets it; a smaller step should leave less of that random walk on the executed targets. Runs a
script of this repository with the patched update:

    python update_step_probe.py ALPHA scripts/evaluate.py ARGS...   (or scripts/run_warp.py ARGS...)
"""
import runpy
import sys

import torch

from rgb_warp import mppi

alpha = float(sys.argv.pop(1))


def step(self, weights, eps):
    if weights.dim() > 1 and weights.shape[0] > 1 and weights.device.type == "cpu":  # as MPPIUpdate.step
        return torch.cat([step(self, w, e) for w, e in zip(weights.split(1), eps.split(1))])
    return alpha * torch.einsum("...n,...nhj->...hj", weights, eps)


mppi.MPPIUpdate.step = step
script = sys.argv.pop(1)
sys.argv[0] = script
print(f"update step x {alpha}; {script} {' '.join(sys.argv[1:])}", flush=True)
runpy.run_path(script, run_name="__main__")
