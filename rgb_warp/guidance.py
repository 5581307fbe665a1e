"""Lateral command guidance: far off its lateral reference, the prior is commanded to step back to it.

A 0.02 s horizon cannot see that walking sideways is what returns a pushed robot to its line (or a standing robot
to its spot): its lateral cost holds the robot where the push left it, and the prior alone never returns. So while
the pelvis is more than ``deadband`` off the task's lateral reference (the ``lateral_position`` term's ``y_des``,
by default the start y), the prior's command gets a lateral velocity toward it, ``gain`` per metre beyond the
deadband, at most ``max_speed``, turned into the pelvis' heading frame and kept within the policy's command
ranges; the gait clock (a standing robot steps) and the planners' cost context (``ctx.command``) see the guided
command. The prior takes the step it was trained for; within the deadband the command is the task's, bit for bit.
With ``pushed_max_speed`` the lateral velocity is at most that while the robot recovers from a push (the recovery
gate's window, RecoveryGate.pushed; with the gate off no push is known and it never acts): a robot still flying
sideways from a push is not asked to reverse at full speed.

Only RGB is guided (pure RL is the baseline), only tasks with a ``lateral_position`` term, and not the
prior-in-the-loop mode (its plans sample command offsets themselves). Elementwise torch arithmetic only (no
trigonometry): one episode and a batch of them compute the same bits.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from rgb_warp.costs import beyond_deadband
from rgb_warp.geometry import heading_cos_sin
from rgb_warp.options import nonnegative, nonnegative_or_none, option
from rgb_warp.tasks import reference_at


@dataclass(frozen=True)
class GuidanceConfig:
    gain: float = option(3.0, flags=("--guidance-gain",), parse=nonnegative,
                         help="[1/s] lateral velocity commanded per metre beyond the deadband; 0: off")
    deadband: float = option(0.05, flags=("--guidance-deadband",), parse=nonnegative,
                             help="[m] no guidance within this distance of the lateral reference")
    max_speed: float = option(1.0, flags=("--guidance-max-speed",), parse=nonnegative,
                              help="[m/s] the largest lateral velocity commanded")
    pushed_max_speed: float | None = option(0.5, flags=("--guidance-pushed-max-speed",), parse=nonnegative_or_none,
                                            help="[m/s] the largest lateral velocity commanded while the robot "
                                                 "recovers from a push (from the push until the recovery gate's "
                                                 "noise hold ends; at most the max speed; needs the recovery gate: "
                                                 "with recovery speed 0 no push is known); none: the max speed")

    def __post_init__(self):
        if not all(math.isfinite(v) and v >= 0 for v in (self.gain, self.deadband, self.max_speed)):
            raise ValueError(f"guidance gain, deadband and max speed must be finite numbers >= 0, got {self}")
        pushed = self.pushed_max_speed
        if pushed is not None and not (math.isfinite(pushed) and pushed >= 0):
            raise ValueError(f"guidance pushed max speed must be a finite number >= 0 (or None: the max speed), "
                             f"got {pushed!r}")

    @property
    def enabled(self) -> bool:
        return self.gain > 0 and self.max_speed > 0


def guides(config: GuidanceConfig, task, prior_in_loop: bool = False) -> bool:
    """Whether RGB's prior is guided on ``task``: guidance is on, the task has a lateral_position term (a
    reference to guide toward) and the plans are not the prior-in-the-loop mode's (they sample the command)."""
    return config.enabled and "lateral_position" in task.costs and not prior_in_loop


def lateral_reference(task):
    """The lateral_position term's y_des: a number, a PiecewiseLinear, or None (the start y)."""
    return task.param("lateral_position", "y_des", None)


COMMAND_KEYS = ("lin_vel_x", "lin_vel_y", "ang_vel_yaw")


def command_limits(command_ranges: dict) -> tuple[torch.Tensor, torch.Tensor]:
    """The policy's trained command ranges (ONNX metadata ``command_ranges``; a missing one: unbounded) as
    (low [3], high [3]) float64: a guided command stays inside them."""
    ranges = [command_ranges.get(key, (-math.inf, math.inf)) for key in COMMAND_KEYS]
    return (torch.tensor([float(r[0]) for r in ranges], dtype=torch.float64),
            torch.tensor([float(r[1]) for r in ranges], dtype=torch.float64))


def guided_commands(config: GuidanceConfig, command: torch.Tensor, qpos: torch.Tensor, line: torch.Tensor,
                    limits: tuple[torch.Tensor, torch.Tensor], pushed: torch.Tensor | None = None) -> torch.Tensor:
    """[E, 3] the task's command [E, 3] plus the guidance's offset, which never carries it beyond the policy's
    command ranges (a robot turned by a push would otherwise be asked for vx > 1); no offset: the command itself.
    ``pushed`` [E] bool: the episodes recovering from a push (command_offsets)."""
    low, high = (x.to(command.device) for x in limits)
    offset = command_offsets(config, qpos, line, pushed)
    offset = torch.minimum(torch.maximum(offset, (low - command).clamp(max=0)), (high - command).clamp(min=0))
    return command + offset


def command_offsets(config: GuidanceConfig, qpos: torch.Tensor, line: torch.Tensor,
                    pushed: torch.Tensor | None = None) -> torch.Tensor:
    """[E, 3] (vx, vy, 0) added to the prior's command: qpos [E, nq], line [E] the lateral reference now; where
    ``pushed`` [E] (bool) and the config has a pushed_max_speed, the lateral speed is at most that."""
    beyond = beyond_deadband(qpos[:, 1] - line, config.deadband)
    limit = torch.full_like(beyond, config.max_speed)
    if pushed is not None and config.pushed_max_speed is not None:
        limit = torch.where(pushed.to(limit.device), min(config.pushed_max_speed, config.max_speed), limit)
    speed = torch.minimum(torch.maximum(-config.gain * beyond, -limit), limit)  # world-frame lateral velocity
    cos, sin = heading_cos_sin(qpos)
    return torch.stack([sin * speed, cos * speed, torch.zeros_like(speed)], dim=-1)  # world (0, v) in the heading frame


class EpisodeGuidance:
    """One episode's guidance (RLController.guidance): ``command(t, task command, qpos)`` at the prior's steps."""

    def __init__(self, config: GuidanceConfig, reference, limits: tuple[torch.Tensor, torch.Tensor]):
        self.config, self.reference, self.limits = config, reference, limits
        self.start_y = 0.0

    def reset(self, qpos: np.ndarray) -> None:
        self.start_y = float(qpos[1])

    def line(self, t: float) -> float:
        return float(reference_at(self.reference, np.array([t]), self.start_y)[0])

    def command(self, t: float, command: np.ndarray, qpos: np.ndarray, pushed: bool = False) -> np.ndarray:
        as_row = lambda x: torch.as_tensor(np.asarray(x, dtype=float))[None]
        line = torch.tensor([self.line(t)], dtype=torch.float64)
        return guided_commands(self.config, as_row(command), as_row(qpos), line, self.limits,
                               torch.tensor([pushed]))[0].numpy()
