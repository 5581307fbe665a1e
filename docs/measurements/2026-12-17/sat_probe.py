"""Probe saturating task costs: the lateral_position and heading terms' squared error c replaced by the
pseudo-Huber 2 d^2 (sqrt(1 + c / d^2) - 1): c for errors well under d, 2 d |e| far beyond, so a large task error
(after a push, a spin) weighs the samples no more greedily than an error of about d does. A variant
'sat=<d_lateral [m]>,<d_heading [rad]>' (joined with '+' to probe.py's variants). The logs of this folder ran it
on commit b992f32, whose terms were quadratic; on later commits it takes the terms' quadratic form
(saturation=None) and saturates that with the package's `costs.saturated`, the same bits:

    SUITE=full python sat_probe.py fastsac lane_change_+0.30 "left 40 N s @ phase 0.50" sat=0.1,0.1 --cell
"""
import functools
import sys

import probe  # noqa: F401  (every RecoveryConfig field and memory= as variants)

from rgb_warp import costs  # noqa: E402

plain = dict(costs.COST_TERMS)


def saturated(name, delta):
    @functools.wraps(plain[name])  # the term's parameters are read from its signature
    def term(rollout, ctx, **params):
        return costs.saturated(plain[name](rollout, ctx, **{**params, "saturation": None}), delta)
    return term


def main() -> None:
    items = sys.argv[4].split("+")
    for item in items:
        if item.startswith("sat="):
            lateral, heading = (float(v) for v in item[4:].split(","))
            costs.COST_TERMS["lateral_position"] = saturated("lateral_position", lateral)
            costs.COST_TERMS["heading"] = saturated("heading", heading)
            print(f"# saturated: lateral_position d {lateral} m, heading d {heading} rad")
    sys.argv[4] = "+".join(i for i in items if not i.startswith("sat=")) or "default"
    probe.diag.main()


if __name__ == "__main__":
    main()
