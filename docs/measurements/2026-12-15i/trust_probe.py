"""Probe a trust region on the planner's correction while recovering: where the gate is open and its opening
keeps a blend (share > 0), the world executes prior + clamp(planned - prior, -delta, delta) per joint instead of
prior + share * (planned - prior). A variant 'trust=<delta>' (joined with '+' to diag.py's variants; written
before --recovery-clip, it does what `diag.py ... blend=1+clip=<delta>` does now);
'scale=<delta>' scales the whole correction down until its largest joint's part is delta (its direction kept);
'yawfree=<delta>' bounds every joint but the hip and waist yaw joints (G1 indices 2, 8, 12), which keep it all:

    SUITE=full python trust_probe.py ppo lane_change_+0.50 "forward 40 N s @ phase 0.00" trust=0.1
"""
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-15h"))
import diag  # noqa: E402

from rgb_warp.batched import runner  # noqa: E402

DELTA = {"value": None, "scale": False, "yawfree": False}
YAW_JOINTS = [2, 8, 12]  # left/right hip yaw, waist yaw in the G1's 29-joint order


def trust_blended(blend, recovering, prior, planned, clip=None):  # clip: the option this probe predates
    correction = planned - prior
    if DELTA["scale"]:
        largest = correction.abs().amax(-1, keepdim=True)
        bounded = correction * torch.clamp(DELTA["value"] / largest.clamp(min=1e-12), max=1.0)
    else:
        bounded = correction.clamp(-DELTA["value"], DELTA["value"])
        if DELTA["yawfree"]:
            bounded[:, YAW_JOINTS] = correction[:, YAW_JOINTS]
    clamped = prior + (blend[:, None] > 0) * bounded
    return torch.where(recovering[:, None], clamped, planned)


def main() -> None:
    items = sys.argv[4].split("+")
    for item in items:
        if item.startswith(("trust=", "scale=", "yawfree=")):
            key, _, value = item.partition("=")
            DELTA["value"], DELTA["scale"], DELTA["yawfree"] = float(value), key == "scale", key == "yawfree"
    sys.argv[4] = "+".join(i for i in items if not i.startswith(("trust=", "scale=", "yawfree="))) or "default"
    if DELTA["value"] is not None:
        runner.blended = trust_blended
    print("# trust region", DELTA["value"], "scaled" if DELTA["scale"] else "per joint",
          "(yaw joints free)" if DELTA["yawfree"] else "")
    sys.argv.append("--cell")
    diag.main()


if __name__ == "__main__":
    main()
