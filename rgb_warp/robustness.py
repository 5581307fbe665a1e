"""What keeps RGB no worse than its prior, on by default: the recovery gate (rgb_warp.recovery: the planner
yields to the prior after a push) and lateral command guidance (rgb_warp.guidance: far off its line, the prior is
commanded back to it). One settings object for the controllers, the batched runner and the suite."""
from __future__ import annotations

from dataclasses import dataclass, field

from rgb_warp.guidance import GuidanceConfig
from rgb_warp.recovery import RecoveryConfig


@dataclass(frozen=True)
class RobustnessConfig:
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    guidance: GuidanceConfig = field(default_factory=GuidanceConfig)
