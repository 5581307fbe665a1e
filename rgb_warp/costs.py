"""Weighted cost terms over batched rollouts, composed at run time.

A term is ``fn(rollout, start, **params) -> [N, T]`` (running cost per step) registered by name; a TaskCost sums
weight * term over steps (and optional terminal terms on the last state). No term: pure RL.
``start`` is the episode's initial qpos (torch [nq]), e.g. the lateral reference of the straight walk.
"""
from __future__ import annotations

import functools
import inspect
import math
from dataclasses import dataclass, field
from typing import Callable

import torch

from rgb_warp.backends.base import Rollout

CostFn = Callable[..., torch.Tensor]
COST_TERMS: dict[str, CostFn] = {}


def register(name: str):
    def decorator(fn: CostFn) -> CostFn:
        COST_TERMS[name] = fn
        return fn

    return decorator


def wrap_angle(x: torch.Tensor) -> torch.Tensor:
    return torch.remainder(x + math.pi, 2 * math.pi) - math.pi


def base_yaw(qpos: torch.Tensor) -> torch.Tensor:
    w, x, y, z = qpos[..., 3], qpos[..., 4], qpos[..., 5], qpos[..., 6]
    return torch.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


COST_STEP = 0.002  # [s] running costs are per this much horizon (see TaskCost.__call__)


@register("lateral_position")
def lateral_position(rollout: Rollout, start: torch.Tensor, y_des: float | None = None) -> torch.Tensor:
    """(y - y_des)^2; y_des defaults to the episode's start y."""
    ref = start[1] if y_des is None else y_des
    return (rollout.qpos[..., 1] - ref) ** 2


@register("heading")
def heading(rollout: Rollout, start: torch.Tensor, yaw_des: float = 0.0) -> torch.Tensor:
    """wrap(yaw - yaw_des)^2."""
    return wrap_angle(base_yaw(rollout.qpos) - yaw_des) ** 2


@register("base_height")
def base_height(rollout: Rollout, start: torch.Tensor, reference=None) -> torch.Tensor:
    """(z - z_des(t))^2 with z_des a function of absolute simulated time (e.g. experiments.PiecewiseLinear)."""
    if reference is None:
        raise ValueError("base_height needs a reference z_des(t)")
    z_des = reference(rollout.time).to(rollout.qpos.dtype)
    return (rollout.qpos[..., 2] - z_des) ** 2


@register("velocity_tracking")
def velocity_tracking(rollout: Rollout, start: torch.Tensor, command=(0.0, 0.0, 0.0)) -> torch.Tensor:
    """||v_xy (heading frame) - (vx, vy)_cmd||^2: the command the prior was given, tracked by the planner."""
    yaw = base_yaw(rollout.qpos)
    c, s = torch.cos(yaw), torch.sin(yaw)
    vx, vy = rollout.qvel[..., 0], rollout.qvel[..., 1]
    forward, lateral = c * vx + s * vy, -s * vx + c * vy
    return (forward - command[0]) ** 2 + (lateral - command[1]) ** 2


@register("prior_distance")
def prior_distance(rollout: Rollout, start: torch.Tensor, prior_targets: torch.Tensor | None = None) -> torch.Tensor:
    """||u - u_prior||^2: keeps samples near the RL prior's targets (needs the planner to pass prior_targets)."""
    if prior_targets is None:
        return torch.zeros(rollout.qpos.shape[:2], device=rollout.qpos.device)
    return ((rollout.targets - prior_targets) ** 2).sum(-1)


@register("torque_limit")
def torque_limit(rollout: Rollout, start: torch.Tensor, kp=None, kd=None, limit=None, margin: float = 0.9):
    """Squared excess of the PD torque over margin x effort limit, summed over joints.
    kp, kd, limit: [J] tensors on the rollout's device (the factory passes the policy's gains)."""
    q_prev = torch.cat([rollout.qpos0[None, None, 7:].expand(rollout.qpos.shape[0], 1, -1), rollout.qpos[:, :-1, 7:]], 1)
    v_prev = torch.cat([rollout.qvel0[None, None, 6:].expand(rollout.qvel.shape[0], 1, -1), rollout.qvel[:, :-1, 6:]], 1)
    tau = kp * (rollout.targets - q_prev) - kd * v_prev
    return (torch.relu(tau.abs() - margin * limit) ** 2).sum(-1)


@dataclass
class CostTerm:
    name: str
    weight: float
    params: dict = field(default_factory=dict)
    terminal: bool = False

    def __post_init__(self):
        if self.name not in COST_TERMS:
            raise ValueError(f"unknown cost term {self.name!r}; registered: {sorted(COST_TERMS)}")
        if not math.isfinite(self.weight) or self.weight < 0:
            raise ValueError(f"cost term {self.name!r}: weight must be finite and >= 0, got {self.weight}")


@dataclass
class TaskCost:
    terms: list[CostTerm] = field(default_factory=list)

    @classmethod
    def from_spec(cls, spec: dict) -> "TaskCost":
        """{"name": weight} or {"name": {"weight": w, "terminal": bool, ...params}}."""
        terms = []
        for name, value in spec.items():
            if isinstance(value, dict):
                value = dict(value)
                weight = float(value.pop("weight"))
                terminal = bool(value.pop("terminal", False))
                terms.append(CostTerm(name, weight, value, terminal))
            else:
                terms.append(CostTerm(name, float(value)))
        return cls(terms)

    @property
    def empty(self) -> bool:
        return not any(t.weight > 0 for t in self.terms)

    def __call__(self, rollout: Rollout, start: torch.Tensor, **extra) -> torch.Tensor:
        """Total cost S [N]: running terms summed over steps, terminal terms on the last state.

        A running term counts per COST_STEP of horizon (the paper's 0.002 s physics step): a coarser rollout
        (5 x 0.004 s) gives the same S for the same trajectory, so the temperature keeps its meaning."""
        step_weight = rollout.dt / COST_STEP
        total = torch.zeros(rollout.qpos.shape[0], dtype=rollout.qpos.dtype, device=rollout.qpos.device)
        for term in self.terms:
            if term.weight == 0:
                continue
            kwargs = {**{k: v for k, v in extra.items() if k in _accepts(term.name)}, **term.params}
            per_step = COST_TERMS[term.name](rollout, start, **kwargs)
            total = total + term.weight * (per_step[:, -1] if term.terminal else step_weight * per_step.sum(dim=1))
        return total


@functools.lru_cache(maxsize=None)
def _accepts(name: str) -> frozenset[str]:
    """Keyword parameters of a registered term (cached: the cost runs on every plan)."""
    return frozenset(inspect.signature(COST_TERMS[name]).parameters) - {"rollout", "start"}
