"""probe.py with the lateral term's error taken T s ahead at the pelvis' *average* lateral velocity (the recovery
gate's running average, time constant 0.5 s, at the plan's start): (y + T vy_avg - y_des)^2, saturated as the
package's term is ('latV=<T>', joined with '+' to probe.py's variants). Unlike the instantaneous velocity
(latT_probe.py) the sway of the gait mostly averages out, and within the 0.02 s horizon the shift is a constant:
it moves the reference back by where the robot is drifting to, so the planner stops speeding toward a line the
robot is already approaching (the package's lateral_position.drift_lookahead since this folder):

    SUITE=full python latV_probe.py fastsac lane_change_+0.50 "left 40 N s @ phase 0.50" latV=0.3 --cell
"""
import functools
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-17"))
import probe  # noqa: E402

from rgb_warp import costs  # noqa: E402
from rgb_warp.batched import runner  # noqa: E402

plain_term, plain_plan = costs.COST_TERMS["lateral_position"], runner._Loop._plan
STATE = {"T": 0.0, "vy": None}


@functools.wraps(plain_term)
def lateral_ahead(rollout, ctx, **params):
    vy = STATE["vy"].to(rollout.qpos.device, rollout.qpos.dtype)
    ahead = rollout.qpos.clone()
    ahead[..., 1] = ahead[..., 1] + STATE["T"] * vy.repeat_interleave(rollout.qpos.shape[0] // len(vy))[:, None]
    return plain_term(replace(rollout, qpos=ahead), ctx, **params)


def plan(self, t, q_rl, generation, command, latest):
    STATE["vy"] = self.gate.average[:, 1].clone()  # world-frame lateral velocity, averaged (updated this step)
    return plain_plan(self, t, q_rl, generation, command, latest)


def main() -> None:
    items = sys.argv[4].split("+")
    for item in items:
        if item.startswith("latV="):
            STATE["T"] = float(item[5:])
            costs.COST_TERMS["lateral_position"] = lateral_ahead
            runner._Loop._plan = plan
    sys.argv[4] = "+".join(i for i in items if not i.startswith("latV=")) or "default"
    print(f"# lateral term on y + {STATE['T']} s x the average vy")
    probe.diag.main()


if __name__ == "__main__":
    main()
