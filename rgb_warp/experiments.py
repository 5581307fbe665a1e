"""The paper's experiments as data: command, duration, cost terms and references."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch


@dataclass(frozen=True)
class PiecewiseLinear:
    """z(t) through the knots (times [s], values); constant outside them."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    def _knots_on(self, like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        # cached per device/dtype: no host->device copy per call (and none inside a captured CUDA graph)
        cache = self.__dict__.setdefault("_cache", {})
        key = (like.device, like.dtype)
        if key not in cache:
            cache[key] = (torch.tensor(self.times, dtype=like.dtype, device=like.device),
                          torch.tensor(self.values, dtype=like.dtype, device=like.device))
        return cache[key]

    def __call__(self, t):
        if isinstance(t, torch.Tensor):  # on the planner's device, no host round trip
            xp, fp = self._knots_on(t)
            tc = t.clamp(xp[0], xp[-1])
            i = (torch.searchsorted(xp, tc, right=True) - 1).clamp(0, len(self.times) - 2)
            u = (tc - xp[i]) / (xp[i + 1] - xp[i])
            return fp[i] + u * (fp[i + 1] - fp[i])
        return np.interp(t, self.times, self.values)


@dataclass(frozen=True)
class Experiment:
    name: str
    command: tuple[float, float, float]  # (vx, vy, wz), given to the prior and used inside rollouts
    duration: float  # seconds of simulated time
    costs: dict = field(default_factory=dict)  # TaskCost.from_spec: name -> weight or {"weight": w, ...params}
    height_reference: PiecewiseLinear | None = None


# Squat (paper Fig. 4: piecewise-linear, 0.71-0.78 m). The RL prior stands at ~0.765 m. Schedule:
# 0-1 s hold 0.76, 1-3 s descend to 0.71, 3-4.5 s hold, 4.5-6.5 s rise to 0.78, 6.5-7.5 s hold, 7.5-8 s back to 0.76.
SQUAT_REFERENCE = PiecewiseLinear(
    times=(0.0, 1.0, 3.0, 4.5, 6.5, 7.5, 8.0), values=(0.76, 0.76, 0.71, 0.71, 0.78, 0.78, 0.76)
)

EXPERIMENTS = {
    "straight_walk": Experiment(
        name="straight_walk",
        command=(1.0, 0.0, 0.0),
        duration=11.265,
        # the paper's straight-walk objective: 25 (y - y_start)^2 + 25 wrap(yaw - 0)^2
        costs={"lateral_position": 25.0, "heading": 25.0},
    ),
    "squat": Experiment(
        name="squat",
        command=(0.0, 0.0, 0.0),
        duration=8.0,
        costs={"base_height": {"weight": 100.0, "reference": SQUAT_REFERENCE}},
        height_reference=SQUAT_REFERENCE,
    ),
}


PAPER_EXPERIMENTS = ("straight_walk", "squat")


def get_experiment(name: str) -> Experiment:
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}; choose from {sorted(EXPERIMENTS)}")
    return EXPERIMENTS[name]
