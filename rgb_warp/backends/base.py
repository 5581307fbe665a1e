"""The rollout-backend protocol: what a planner may ask of a physics engine."""
from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
import torch

# Warp's current stream is one per device, shared by all threads: code that sets it (an eager launch, a graph
# capture) holds this lock, and graph launches name their stream, so that batches or planners in several threads
# never launch onto each other's streams.
WARP_STREAM_LOCK = threading.RLock()


def with_index(device: torch.device) -> torch.device:
    """'cuda' as the current CUDA device with its index ('cuda' != 'cuda:0' for torch, and tensors carry one)."""
    if device.type == "cuda" and device.index is None:
        return torch.device("cuda", torch.cuda.current_device())
    return device


def per_rollout(x: torch.Tensor, group: int) -> torch.Tensor:
    """Per start state [E, ...] -> per rollout [E * group, ...]; one start state: shared, [...] (the shapes of a
    single episode's Rollout.qpos0 and CostContext)."""
    return x[0] if len(x) == 1 else x.repeat_interleave(group, dim=0)


@dataclass(frozen=True)
class SimState:
    """The physics state a plan starts from (host copy of the world's state)."""

    time: float
    qpos: np.ndarray
    qvel: np.ndarray
    act: np.ndarray
    qacc_warmstart: np.ndarray

    @classmethod
    def from_data(cls, data: mujoco.MjData) -> SimState:
        return cls(
            float(data.time), data.qpos.copy(), data.qvel.copy(), data.act.copy(), data.qacc_warmstart.copy()
        )

    def validate(self) -> None:
        for name in ("qpos", "qvel", "act"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise FloatingPointError(f"planner was given a non-finite state ({name} has NaN/inf)")


@dataclass(frozen=True)
class StartStates:
    """The start states of a batch of E episodes (one per episode, all at the same simulated time): arrays
    [E, .], host numpy or torch on any device (a backend copies them where it needs them)."""

    time: float
    qpos: Any
    qvel: Any
    act: Any
    qacc_warmstart: Any

    @classmethod
    def from_datas(cls, datas: list[mujoco.MjData], time: float) -> StartStates:
        rows = lambda name: np.stack([getattr(d, name) for d in datas])
        return cls(time, rows("qpos"), rows("qvel"), rows("act"), rows("qacc_warmstart"))

    @classmethod
    def of(cls, state: SimState) -> StartStates:
        """One start state as a batch of one."""
        return cls(state.time, state.qpos[None], state.qvel[None], state.act[None], state.qacc_warmstart[None])

    @property
    def num_starts(self) -> int:
        return len(self.qpos)


@dataclass
class Rollout:
    """Batched trajectory features on the planner's device. Index t is the state after physics step t."""

    qpos: torch.Tensor  # [N, T, nq]
    qvel: torch.Tensor  # [N, T, nv]
    targets: torch.Tensor  # [N, T, J]  ctrl applied during step t
    time: torch.Tensor  # [T]  absolute simulated time of each state
    qpos0: torch.Tensor  # [nq]  start state (a batch of episodes: [N, nq], each rollout's own)
    qvel0: torch.Tensor  # [nv]  (or [N, nv])
    overflow: torch.Tensor | None = None  # [N] bool: a contact/constraint buffer overflowed in that world
    dt: float = 0.002  # the rollout's physics step [s]
    prior_targets: torch.Tensor | None = None  # [N, T, J] prior in the loop: each rollout's own policy targets

    def diverged(self, max_speed: float = 1e3) -> torch.Tensor:
        """[N] bool: non-finite or blown-up rollouts (or overflowed buffers)."""
        finite = torch.isfinite(self.qpos).all(dim=(1, 2)) & torch.isfinite(self.qvel).all(dim=(1, 2))
        bounded = self.qvel.abs().amax(dim=(1, 2)) < max_speed
        bad = ~(finite & bounded)
        if self.overflow is not None:
            bad = bad | self.overflow
        return bad


class RolloutBackend(ABC):
    """N open-loop rollouts of T physics steps from one state, everything on ``self.device``; or, built with
    ``num_starts`` E > 1 (a batch of episodes), from E states, rollout i from state i // (N / E).

    What the planner calls:
    - ``load_state(state)``: the start state of the next rollouts (validated: a NaN state is refused);
    - ``load_states(states)``: E start states (StartStates; optional: backends that batch episodes);
    - ``run_loaded(targets [N, T, J]) -> Rollout`` from the loaded state (its tensors may be views of the
      backend's buffers, valid until the next rollout); by default the horizon as one ``run_chunk``, so a backend
      implements either ``run_loaded`` or the two chunk methods below;
    - ``capture_plan(iterate, generators, reset)``: optional; capture ``iterate(run_loaded)`` (a whole planning
      iteration) as one graph and return its replay function, or None where the backend cannot;
    - ``run_chunk(start, targets [N, n, J])``: optional (the prior-in-the-loop mode); steps start..start+n of
      the horizon, continuing from the previous chunk (from the loaded state when start is 0); returns the
      last states (qpos [N, nq], qvel [N, nv]); ``loaded_rollout()`` then gives the whole horizon's Rollout;
    - ``graph_mode``: what the backend replays by itself ("horizon" or "none");
    - ``close()``: free threads and device buffers.
    ``rollout(state, targets)`` is load + run with outputs that stay valid (tests, profiling).
    """

    name: str = "base"
    graph_mode: str = "none"
    num_starts: int = 1  # start states per load (episodes of a batch)

    def __init__(self, model: mujoco.MjModel, num_samples: int, horizon_steps: int, device: str | torch.device,
                 num_starts: int = 1):
        if num_samples < 1:
            raise ValueError(f"num_samples must be >= 1, got {num_samples}")
        if num_starts < 1 or num_samples % num_starts:
            raise ValueError(f"num_starts must be >= 1 and divide num_samples ({num_samples}), got {num_starts}")
        if horizon_steps < 1:
            raise ValueError(f"horizon_steps must be >= 1, got {horizon_steps}")
        self.model = model
        self.num_samples = num_samples
        self.horizon_steps = horizon_steps
        self.device = with_index(torch.device(device))
        self.timestep = float(model.opt.timestep)
        self.num_starts = num_starts

    @property
    def group(self) -> int:
        """Rollouts per start state."""
        return self.num_samples // self.num_starts

    def _check_targets(self, targets: torch.Tensor) -> None:
        expected = (self.num_samples, self.horizon_steps, self.model.nu)
        if tuple(targets.shape) != expected:
            raise ValueError(f"targets have shape {tuple(targets.shape)}, backend expects {expected}")

    @abstractmethod
    def load_state(self, state: SimState) -> None: ...

    def load_states(self, states: StartStates) -> None:
        raise NotImplementedError(f"the {self.name!r} backend cannot roll out from several start states")

    def _check_states(self, states: StartStates) -> None:
        if states.num_starts != self.num_starts:
            raise ValueError(f"{states.num_starts} start states for a backend built for {self.num_starts}")

    def run_loaded(self, targets: torch.Tensor) -> Rollout:
        """The whole horizon as one chunk (backends that cannot run chunks override this)."""
        self._check_targets(targets)
        self.run_chunk(0, targets)
        return self.loaded_rollout()

    def capture_plan(self, iterate: Callable[[Callable[[torch.Tensor], Rollout]], Any],
                     generators: list[torch.Generator], reset: Callable[[], None] | None = None
                     ) -> Callable[[], Any] | None:
        """``generators``: the random generators ``iterate`` draws from (they advance on each replay); ``reset``:
        called after the capture's warm-up runs so that they leave no trace (e.g. an adaptive sampler's state)."""
        return None

    @property
    def supports_chunks(self) -> bool:
        return type(self).run_chunk is not RolloutBackend.run_chunk

    def run_chunk(self, start: int, targets: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        raise NotImplementedError(f"the {self.name!r} backend cannot roll out in chunks (prior-in-the-loop mode)")

    def loaded_rollout(self) -> Rollout:
        raise NotImplementedError(f"the {self.name!r} backend cannot roll out in chunks (prior-in-the-loop mode)")

    def _check_chunk(self, start: int, targets: torch.Tensor) -> int:
        stop = start + targets.shape[1]
        if targets.shape[0] != self.num_samples or targets.shape[2] != self.model.nu or not 0 <= start < stop \
                or stop > self.horizon_steps:
            raise ValueError(f"chunk of shape {tuple(targets.shape)} at step {start} does not fit the backend's "
                             f"(N={self.num_samples}, T={self.horizon_steps}, J={self.model.nu})")
        return stop

    def rollout(self, state: SimState, targets: torch.Tensor) -> Rollout:
        self.load_state(state)
        r = self.run_loaded(targets)
        return Rollout(r.qpos.clone(), r.qvel.clone(), targets, r.time.clone(), r.qpos0.clone(), r.qvel0.clone(),
                       r.overflow, r.dt)

    def close(self) -> None:  # noqa: B027  (optional: most backends hold nothing to free)
        pass
