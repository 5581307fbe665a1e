"""What keeps RGB no worse than its prior, on by default: the recovery gate (rgb_warp.recovery: the planner
yields to the prior after a push) and lateral command guidance (rgb_warp.guidance: far off its line, the prior is
commanded back to it). One settings object for the controllers, the batched runner and the suite."""
from __future__ import annotations

from dataclasses import dataclass, field

from rgb_warp.guidance import GuidanceConfig
from rgb_warp.recovery import RecoveryConfig


@dataclass(frozen=True)
class RobustnessConfig:
    """The guidance knows a push from the recovery gate: with the gate off (recovery speed 0) the guidance's pushed
    max speed never acts, and it guides at its max speed throughout."""

    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    guidance: GuidanceConfig = field(default_factory=GuidanceConfig)

    def check_task(self, task) -> None:
        """Refuse a task that needs what these settings switch off: the heading term's ``rate_after_push`` acts
        while the recovery gate reports a push, so with the gate off (recovery speed 0) it would never act."""
        if task.param("heading", "rate_after_push", False) and self.recovery.speed <= 0:
            raise ValueError(f"task {task.name!r}: the heading term's rate_after_push needs the recovery gate "
                             f"(recovery speed > 0, got {self.recovery.speed})")
