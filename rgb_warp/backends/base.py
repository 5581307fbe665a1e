"""The rollout-backend interface: N open-loop rollouts of T physics steps from one state."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import mujoco
import numpy as np
import torch


@dataclass(frozen=True)
class SimState:
    """The physics state a plan starts from (host copy of the world's state)."""

    time: float
    qpos: np.ndarray
    qvel: np.ndarray
    act: np.ndarray
    qacc_warmstart: np.ndarray

    @classmethod
    def from_data(cls, data: mujoco.MjData) -> "SimState":
        return cls(
            float(data.time), data.qpos.copy(), data.qvel.copy(), data.act.copy(), data.qacc_warmstart.copy()
        )

    def validate(self) -> None:
        for name in ("qpos", "qvel", "act"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise FloatingPointError(f"planner was given a non-finite state ({name} has NaN/inf)")


@dataclass
class Rollout:
    """Batched trajectory features on the planner's device. Index t is the state after physics step t."""

    qpos: torch.Tensor  # [N, T, nq]
    qvel: torch.Tensor  # [N, T, nv]
    targets: torch.Tensor  # [N, T, J]  ctrl applied during step t
    time: torch.Tensor  # [T]  absolute simulated time of each state
    qpos0: torch.Tensor  # [nq]  start state
    qvel0: torch.Tensor  # [nv]
    overflow: torch.Tensor | None = None  # [N] bool: a contact/constraint buffer overflowed in that world
    dt: float = 0.002  # the rollout's physics step [s]

    def diverged(self, max_speed: float = 1e3) -> torch.Tensor:
        """[N] bool: non-finite or blown-up rollouts (or overflowed buffers)."""
        finite = torch.isfinite(self.qpos).all(dim=(1, 2)) & torch.isfinite(self.qvel).all(dim=(1, 2))
        bounded = self.qvel.abs().amax(dim=(1, 2)) < max_speed
        bad = ~(finite & bounded)
        if self.overflow is not None:
            bad = bad | self.overflow
        return bad


class RolloutBackend(ABC):
    """rollout(state, targets [N, T, J]) -> Rollout, everything on ``self.device``."""

    name: str = "base"

    def __init__(self, model: mujoco.MjModel, num_samples: int, horizon_steps: int, device: str | torch.device):
        if num_samples < 1:
            raise ValueError(f"num_samples must be >= 1, got {num_samples}")
        if horizon_steps < 1:
            raise ValueError(f"horizon_steps must be >= 1, got {horizon_steps}")
        self.model = model
        self.num_samples = num_samples
        self.horizon_steps = horizon_steps
        self.device = torch.device(device)
        self.timestep = float(model.opt.timestep)

    def _check_targets(self, targets: torch.Tensor) -> None:
        expected = (self.num_samples, self.horizon_steps, self.model.nu)
        if tuple(targets.shape) != expected:
            raise ValueError(f"targets have shape {tuple(targets.shape)}, backend expects {expected}")

    @abstractmethod
    def rollout(self, state: SimState, targets: torch.Tensor) -> Rollout: ...

    def close(self) -> None:
        pass
