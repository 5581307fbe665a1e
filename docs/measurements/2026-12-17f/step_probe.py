"""Records every plan's MPPI update (sum_n w_n eps_n) and the noise it was drawn with, per joint group, to test
whether the updates' consistency across plans tells a task that needs a sustained offset from the prior in the
legs (the squat) from one that does not (the walks): the statistic of cumulative step-size adaptation.

    python step_probe.py <task> <policy> [duration]     # e.g. squat fastsac 3

Per plan z = step / sigma_eff x sqrt(ESS) (unit variance per coordinate if the weights ignored the noise); an
evolution path p <- (1 - c) p + sqrt(c (2 - c)) z with c = 1/20 plans; prints mean |p|^2 / dim per group (1: no
consistent direction; > 1: the updates keep pointing the same way).
"""
import sys

import torch

from rgb_warp import mppi
from rgb_warp.cli import main
from rgb_warp.sampling import GaussianKnotSampler

task, policy = sys.argv[1], sys.argv[2]
duration = sys.argv[3] if len(sys.argv) > 3 else "3"
RECORD = []
_step, _call = mppi.MPPIUpdate.step, GaussianKnotSampler.__call__
LAST = {}


def call(self, mean):
    eps = _call(self, mean)
    LAST["sigma"] = (self.sigma * self.scale[:, None]).clone()  # [E, J]
    return eps


def step(self, weights, eps):
    out = _step(self, weights, eps)
    ess = 1.0 / (weights ** 2).sum(-1).clamp_min(1e-30)
    RECORD.append((out.clone(), LAST["sigma"], ess.clone()))
    return out


mppi.MPPIUpdate.step = step
GaussianKnotSampler.__call__ = call
main(["--mode", "sync", "--engine", "batched", "--seed", "0", "--task", task, "--policy", policy, "--controller",
      "rgb", "--duration", duration, "--no-plots", "--out", f"/tmp/step_probe_{task}_{policy}"])

from rgb_warp.factory import load_setup  # noqa: E402

names = load_setup(policy).info.joint_names
legs = torch.tensor([mppi._is_leg(n) for n in names])
groups = {"legs": legs, "upper": ~legs}
c = 1 / 20
path = {g: None for g in groups}
stats = {g: [] for g in groups}
for out, sigma, ess in RECORD:
    z = out[0] / sigma[0].clamp_min(1e-9) * ess[0].sqrt()  # [H, J]
    for g, m in groups.items():
        zg = z[:, m]
        path[g] = zg * (c * (2 - c)) ** 0.5 if path[g] is None else (1 - c) * path[g] + (c * (2 - c)) ** 0.5 * zg
        stats[g].append(float((path[g] ** 2).mean()))
n = len(RECORD)
for g in groups:
    s = torch.tensor(stats[g])
    print(f"{task} {policy} {g}: plans {n}, |p|^2/dim mean {s[n // 5:].mean():.2f} (after the first fifth), "
          f"quartiles {s[n // 5:].quantile(torch.tensor([0.25, 0.5, 0.75])).tolist()}")
