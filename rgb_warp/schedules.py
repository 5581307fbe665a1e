"""Functions of simulated time: piecewise-linear references (z_des(t), y_des(t), ...) and command schedules."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch


def _check_knots(what: str, times, values_len: int) -> None:
    if len(times) < 1 or len(times) != values_len:
        raise ValueError(f"{what}: need as many values as times (at least one), got {len(times)} times and "
                         f"{values_len} values")
    if not all(math.isfinite(t) for t in times):
        raise ValueError(f"{what}: times must be finite, got {tuple(times)}")
    if any(b <= a for a, b in zip(times, times[1:])):
        raise ValueError(f"{what}: times must be strictly increasing, got {tuple(times)}")


def _interpolate(xp: torch.Tensor, fp: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    """Piecewise-linear through knots xp [K] with values fp [..., K] at times t, constant outside: [..., *t]."""
    if len(xp) == 1:
        return fp[..., 0, None].expand(*fp.shape[:-1], *t.shape)
    tc = t.clamp(xp[0], xp[-1])
    i = (torch.searchsorted(xp, tc, right=True) - 1).clamp(0, len(xp) - 2)
    u = (tc - xp[i]) / (xp[i + 1] - xp[i])
    return fp[..., i] + u * (fp[..., i + 1] - fp[..., i])


@dataclass(frozen=True)
class PiecewiseLinear:
    """r(t) through the knots (times [s], values); constant outside them. Evaluates numbers, numpy arrays and
    torch tensors (on the tensor's device, without a host round trip: safe inside a captured CUDA graph)."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self):
        object.__setattr__(self, "times", tuple(float(t) for t in self.times))
        object.__setattr__(self, "values", tuple(float(v) for v in self.values))
        _check_knots("PiecewiseLinear", self.times, len(self.values))
        if not all(math.isfinite(v) for v in self.values):
            raise ValueError(f"PiecewiseLinear: values must be finite, got {self.values}")

    def _knots_on(self, like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        # cached per device/dtype: no host->device copy per call (and none inside a captured CUDA graph)
        cache = self.__dict__.setdefault("_cache", {})
        key = (like.device, like.dtype)
        if key not in cache:
            cache[key] = (torch.tensor(self.times, dtype=like.dtype, device=like.device),
                          torch.tensor(self.values, dtype=like.dtype, device=like.device))
        return cache[key]

    def __call__(self, t):
        if isinstance(t, torch.Tensor):
            return _interpolate(*self._knots_on(t), t)
        return np.interp(t, self.times, self.values)

    @classmethod
    def constant(cls, value: float) -> PiecewiseLinear:
        return cls((0.0,), (value,))


COMMAND_KINDS = ("constant", "linear")


@dataclass(frozen=True)
class CommandSchedule:
    """The prior's velocity command (vx, vy, wz) over time: piecewise constant (each value holds from its time
    on) or linear between the times. Before the first time the first value holds."""

    times: tuple[float, ...]
    values: tuple[tuple[float, float, float], ...]
    kind: str = "constant"

    def __post_init__(self):
        object.__setattr__(self, "times", tuple(float(t) for t in self.times))
        values = tuple(tuple(float(c) for c in v) for v in self.values)
        object.__setattr__(self, "values", values)
        _check_knots("CommandSchedule", self.times, len(values))
        if any(len(v) != 3 or not all(math.isfinite(c) for c in v) for v in values):
            raise ValueError(f"CommandSchedule: each command is three finite numbers (vx, vy, wz), got {values}")
        if self.kind not in COMMAND_KINDS:
            raise ValueError(f"CommandSchedule: kind must be one of {COMMAND_KINDS}, got {self.kind!r}")

    @classmethod
    def constant(cls, command) -> CommandSchedule:
        return cls((0.0,), (tuple(command),))

    def __call__(self, t: float) -> np.ndarray:
        values = np.array(self.values)
        if self.kind == "linear":
            return np.array([np.interp(t, self.times, values[:, k]) for k in range(3)])
        i = max(0, int(np.searchsorted(self.times, t + 1e-9, side="right")) - 1)
        return values[i].copy()

    def first(self) -> tuple[float, float, float]:
        return self.values[0]


class PerEpisode:
    """A cost parameter with its own value for each of E episodes of a batch (numbers, or PiecewiseLinear
    references that share their knot times), each for its ``group`` consecutive rollouts. Called with the
    rollouts' times [T] it gives [E * group, T] in a few device ops (no loop over episodes)."""

    def __init__(self, values, group: int):
        values = list(values)
        refs = [v for v in values if isinstance(v, PiecewiseLinear)]
        times = refs[0].times if refs else (0.0,)
        if any(r.times != times for r in refs):
            raise ValueError(f"episodes of one batch must share a reference's knot times (got "
                             f"{sorted({r.times for r in refs})}); run them in separate batches")
        if not all(isinstance(v, PiecewiseLinear) or (isinstance(v, (int, float)) and math.isfinite(v))
                   for v in values):
            raise ValueError(f"a per-episode parameter takes numbers or PiecewiseLinear references, got {values}")
        rows = [v.values if isinstance(v, PiecewiseLinear) else (float(v),) * len(times) for v in values]
        self.times, self.values, self.group = times, np.array(rows), group
        self._cache: dict = {}

    def __call__(self, t: torch.Tensor) -> torch.Tensor:
        key = (t.device, t.dtype)
        if key not in self._cache:  # no host->device copy per call (nor inside a captured CUDA graph)
            self._cache[key] = (torch.tensor(self.times, dtype=t.dtype, device=t.device),
                                torch.tensor(self.values, dtype=t.dtype, device=t.device))
        return _interpolate(*self._cache[key], t).repeat_interleave(self.group, dim=0)
