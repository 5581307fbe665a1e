"""Trace pushed episodes every `step` s: lateral y, pelvis height, yaw, velocity, the recovery gate and the size
of the planner's correction (the largest joint's |plan - prior|, whether executed or not).

    SUITE=full python diag.py fastsac straight_walk "forward 40 N s @ phase 0.50" default 1 [from until step]

The variants are cell_probe.py's (2026-12-15g), plus blend=<x>, on=all|forward and clip=<rad> (`settings`); with
`--cell` after the variant it prints cell_probe's per-seed summary instead of the traces.
"""
import os
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-15g"))
import cell_probe  # noqa: E402

from rgb_warp import recovery  # noqa: E402
from rgb_warp.batched import runner  # noqa: E402
from rgb_warp.config import PlannerModelConfig  # noqa: E402
from rgb_warp.factory import load_setup  # noqa: E402
from rgb_warp.suite import full, pushes, robust  # noqa: E402

torch.set_num_threads(2)
LOG = {"gate": {}, "correction": {}}
plain_update, plain_apply, plain_settings = recovery.RecoveryGate.update, runner._Loop._apply, cell_probe.settings


def logged_update(self, t, qvel, qpos):
    out = plain_update(self, t, qvel, qpos)
    LOG["gate"][round(t, 3)] = out.clone()
    return out


def logged_apply(self, plan, t, q_rl):
    out = plain_apply(self, plan, t, q_rl)
    LOG["correction"][round(t, 3)] = (out - q_rl.double()).abs().amax(-1)
    return out


def settings(variant: str):
    """cell_probe's variants plus blend=<x> (--recovery-blend), on=all|forward (--recovery-blend-on) and
    clip=<rad> (--recovery-clip)."""
    ours = {"blend": float, "on": str, "clip": float}  # clip: --recovery-clip (added 2026-12-15i)
    items = [v.partition("=") for v in variant.split("+")]
    rest = "+".join(k + s + v for k, s, v in items if k not in ours) or "default"
    kind, rob, planner = plain_settings(rest)
    for key, _, value in items:
        if key in ours:
            field = {"blend": "blend", "on": "blend_on", "clip": "clip"}[key]
            rob = replace(rob, recovery=replace(rob.recovery, **{field: ours[key](value)}))
    return kind, rob, planner


def main() -> None:
    if "--cell" in sys.argv:  # cell_probe's summary of the cell, with these settings
        sys.argv.remove("--cell")
        cell_probe.settings = settings
        return cell_probe.main()
    recovery.RecoveryGate.update, runner._Loop._apply = logged_update, logged_apply
    prior, task_name, push, variant = sys.argv[1:5]
    seeds = [int(s) for s in sys.argv[5].split(",")]
    start, until, step = (float(x) for x in (sys.argv[6:9] + ["2.8", "inf", "0.1"][len(sys.argv[6:9]):]))
    suite = {"robust": robust, "pushes": pushes, "full": full}[os.environ.get("SUITE", "full")](5)
    cases = [c for c in suite if (c.prior, c.task.name) == (prior, task_name) and c.push.startswith(push)
             and c.seed in seeds]
    kind, rob, planner = settings(variant)
    setup = load_setup(prior, planner=PlannerModelConfig().options())
    results = runner.run_batch(setup, [runner.Episode(c.task, c.seed) for c in cases], kind, planner, "mujoco",
                               robustness=rob)
    for e, (result, case) in enumerate(zip(results, cases)):
        tr = result.trajectory
        print(case.push, "seed", case.seed, variant, "fell at", tr.fall_time)
        w, x, y, z = tr.base_quat.T
        yaw = np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
        for t in np.arange(start, min(until, tr.time[-1]), step):
            i = int(np.argmin(np.abs(tr.time - t)))
            gate, correction = (LOG[k].get(round(tr.time[i], 3)) for k in ("gate", "correction"))
            print(f"  t {tr.time[i]:.2f} y {tr.base_pos[i, 1] - tr.base_pos[0, 1]:+.2f} z {tr.base_pos[i, 2]:.2f} "
                  f"yaw {yaw[i]:+6.1f} v {tr.base_lin_vel[i, 0]:+.2f},{tr.base_lin_vel[i, 1]:+.2f} "
                  f"gate {int(gate[e]) if gate is not None else '-'} "
                  f"correction {float(correction[e]) if correction is not None else float('nan'):.3f}")


if __name__ == "__main__":
    main()
