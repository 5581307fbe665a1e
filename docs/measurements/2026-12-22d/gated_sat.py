"""Probe: the lateral term saturates only while the robot recovers from a push (RecoveryGate.pushed: from the
gate's opening until --recovery-noise-hold s after it closes); otherwise its scale is CALM (a number [m], or
'none': quadratic). Patched onto the package, then scripts/evaluate.py runs with the remaining arguments:

    CALM=none python gated_sat.py --suite robust --out /tmp/x
"""
import importlib.util
import os
import sys
from pathlib import Path

from rgb_warp import costs, mppi
from rgb_warp.backends.base import per_rollout

CALM = None if os.environ.get("CALM", "none") == "none" else float(os.environ["CALM"])
plain_context, plain_noise = mppi.KnotMPPI._context, mppi.KnotMPPI.noise_factors


def context(self, prior_knots, command, drift):
    self._probe_ctx = plain_context(self, prior_knots, command, drift)
    return self._probe_ctx


def noise_factors(self, task_command, pushed=None):  # called once per plan, after _context, with the pushed flags
    flags = pushed if pushed is not None else task_command.new_zeros(len(task_command), dtype=bool)
    self._probe_ctx.pushed = per_rollout(flags[:, None], self.config.num_samples)
    return plain_noise(self, task_command, pushed)


@costs.register("lateral_position", replace=True, check=costs.COST_CHECKS.get("lateral_position"))
def lateral_position(rollout, ctx, y_des=None, saturation=costs.TASK_SATURATION,
                     drift_lookahead=costs.DRIFT_LOOKAHEAD):
    ref = ctx.start_qpos[..., 1:2] if y_des is None else y_des
    y = rollout.qpos[..., 1] + drift_lookahead * ctx.drift[..., 1:2]
    squared = (y - ref) ** 2
    calm = squared if CALM is None else costs.saturated(squared, CALM)
    return costs.torch.where(ctx.pushed, costs.saturated(squared, saturation), calm)


mppi.KnotMPPI._context, mppi.KnotMPPI.noise_factors = context, noise_factors
spec = importlib.util.spec_from_file_location("evaluate", Path(__file__).resolve().parents[3] / "scripts/evaluate.py")
evaluate = importlib.util.module_from_spec(spec)
spec.loader.exec_module(evaluate)
sys.exit(evaluate.main(sys.argv[1:]))
