"""probe.py (trace or --cell) with the lateral guidance taken ahead at the drift: GD=<s> adds <s> x the recovery
gate's average lateral velocity to the pelvis' y the guidance sees (as the lateral cost's drift_lookahead does):

QUIET=<x>: the prior alone where a plan improves on its mean by < x lambda; CLIP=<rad> bounds every executed
correction; MPPI=k=v,... sets planner fields (e.g. ess_target=0); DL=<s> sets the lateral term's drift_lookahead.

    GD=0.5 SUITE=robust python gd_probe.py ppo straight_walk "left 30" default 0,1,2,3,4 --cell
"""
import os
import sys
from dataclasses import fields, replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-17"))
import probe  # noqa: E402
import torch  # noqa: E402

from rgb_warp import costs, mppi  # noqa: E402
from rgb_warp.batched import runner  # noqa: E402

if "DL" in os.environ:  # the lateral term's drift_lookahead default (inspect reads __defaults__ when tasks build)
    y_des, saturation, _ = costs.lateral_position.__defaults__
    costs.lateral_position.__defaults__ = (y_des, saturation, float(os.environ["DL"]))
    print(f"# lateral drift_lookahead {os.environ['DL']} s")

plain_command = runner._Loop._command
AHEAD = float(os.environ.get("GD", "0"))


def command_ahead(self, k, qpos):
    if AHEAD and self.guidance is not None and self.gate.average is not None:
        qpos = qpos.clone()
        qpos[:, 1] += AHEAD * self.gate.average[:, 1].to(qpos.dtype)
    return plain_command(self, k, qpos)


runner._Loop._command = command_ahead
CLIP = float(os.environ.get("CLIP", "inf"))  # [rad] each joint's executed correction bounded, always
plain_apply = runner._Loop._apply


def apply_clipped(self, plan, t, q_rl):
    out = plain_apply(self, plan, t, q_rl)
    return q_rl.double() + (out - q_rl.double()).clamp(-CLIP, CLIP)


if CLIP < float("inf"):
    runner._Loop._apply = apply_clipped
    print(f"# every executed correction within +-{CLIP} rad")
QUIET = float(os.environ.get("QUIET", "0"))  # no correction where the plan improves on its mean by < QUIET x lambda
QUIET_LOG = []
plain_plan_batch = mppi.KnotMPPI.plan_batch


def plan_batch_quiet(self, states, mean_knots, prior_knots, command, drift=None):
    knots, costs, stats = plain_plan_batch(self, states, mean_knots, prior_knots, command, drift)
    weights = torch.stack([mppi.importance_weights(c, self.config.temperature, self.config.temperature_mode)
                           for c in costs])
    finite = torch.where(torch.isfinite(costs), costs, torch.zeros_like(costs))
    improvement = costs[:, 0] - (weights * finite).sum(1)
    quiet = improvement < QUIET * self.config.temperature
    QUIET_LOG.append(quiet.float().mean().item())
    return torch.where(quiet[:, None, None], prior_knots, knots), costs, stats


if QUIET > 0:
    mppi.KnotMPPI.plan_batch = plan_batch_quiet
    print(f"# the prior alone where a plan improves on its mean by less than {QUIET} x lambda")
if "MPPI" in os.environ:  # planner fields, e.g. MPPI=ess_target=0,sigma=0.1
    changes = dict(item.split("=") for item in os.environ["MPPI"].split(","))
    plain_settings = probe.settings

    def settings_with_planner(variant):
        kind, rob, planner = plain_settings(variant)
        kinds = {f.name: type(f.default) for f in fields(planner)}
        return kind, rob, replace(planner, **{k: kinds[k](v) for k, v in changes.items()})

    probe.diag.settings = settings_with_planner
    print(f"# planner {changes}")
print(f"# guidance's y taken {AHEAD} s ahead at the average drift")
if __name__ == "__main__":
    probe.diag.main()
    if QUIET_LOG:
        print(f"# plans without a correction: {sum(QUIET_LOG) / len(QUIET_LOG):.1%}")
