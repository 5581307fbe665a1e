"""probe.py with the lateral term on where the pelvis would be in T s at its current lateral velocity:
(y + T vy - y_des)^2, saturated as the package's term is ('latT=<T>', joined with '+' to probe.py's variants).
A 0.02 s horizon's lateral cost rewards speed toward the line and nothing slows the robot before it arrives;
with T > 0 it asks for an approach velocity of about -error / T (a damped approach):

    SUITE=full python latT_probe.py fastsac lane_change_+0.50 "left 40 N s @ phase 0.50" latT=0.3 --cell
"""
import functools
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-17"))
import probe  # noqa: E402

from rgb_warp import costs  # noqa: E402

plain = costs.COST_TERMS["lateral_position"]
LOOKAHEAD = {"T": 0.0}


@functools.wraps(plain)
def lateral_ahead(rollout, ctx, **params):
    ahead = rollout.qpos.clone()
    ahead[..., 1] = ahead[..., 1] + LOOKAHEAD["T"] * rollout.qvel[..., 1]
    return plain(replace(rollout, qpos=ahead), ctx, **params)


def main() -> None:
    items = sys.argv[4].split("+")
    for item in items:
        if item.startswith("latT="):
            LOOKAHEAD["T"] = float(item[5:])
            costs.COST_TERMS["lateral_position"] = lateral_ahead
    sys.argv[4] = "+".join(i for i in items if not i.startswith("latT=")) or "default"
    print(f"# lateral term on y + {LOOKAHEAD['T']} s x vy")
    probe.diag.main()


if __name__ == "__main__":
    main()
