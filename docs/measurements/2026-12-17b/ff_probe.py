"""Probe a feed-forward term in the lateral command guidance: the prior is also commanded the lateral
reference's own velocity (d y_des / dt, a lane change's ramp), so a lane change follows its reference instead of
approaching it exponentially after the ramp (the feedback alone: 1.5 m/s per metre). Variant 'ff' (joined with '+'
to probe.py's variants; batched engine only):

    SUITE=full python ff_probe.py fastsac lane_change_+0.50 "left 40 N s @ phase 0.50" ff --cell
"""
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-17"))
import probe  # noqa: E402,F401  (every RecoveryConfig field as a variant)

from rgb_warp import guidance  # noqa: E402
from rgb_warp.batched import runner  # noqa: E402

RATE = {"now": None}
plain_offsets = guidance.command_offsets


def offsets_with_rate(config, qpos, line):
    beyond = guidance.beyond_deadband(qpos[:, 1] - line, config.deadband)
    speed = (RATE["now"] - config.gain * beyond).clamp(-config.max_speed, config.max_speed)
    cos, sin = guidance.heading_cos_sin(qpos)
    return torch.stack([sin * speed, cos * speed, torch.zeros_like(speed)], dim=-1)


def command_with_rate(self, k, qpos):
    if self.guidance is None:
        return self.commands[k]
    config, lines, limits = self.guidance
    step = self.decimation * self.dt
    RATE["now"] = (lines[min(k + 1, len(lines) - 1)] - lines[k]) / step  # the reference's velocity ahead
    return guidance.guided_commands(config, self.commands[k], qpos.to(self.device, torch.float64), lines[k], limits)


def main() -> None:
    items = sys.argv[4].split("+")
    if "ff" in items:
        runner._Loop._command = command_with_rate
        guidance.command_offsets = offsets_with_rate
        probe.diag.cell_probe.plain_offsets = offsets_with_rate  # --cell: cell_probe wraps this one
        print("# guidance with the reference's velocity fed forward")
    sys.argv[4] = "+".join(i for i in items if i != "ff") or "default"
    probe.diag.main()


if __name__ == "__main__":
    main()
