"""Weighted cost terms over batched rollouts, composed at run time.

A term is ``fn(rollout, ctx, **params) -> [N, T]`` (running cost per step), registered by name. ``ctx`` is a
CostContext: what a term may read besides the rollout (the episode's start, the prior's command and targets,
the PD gains and effort limits). A parameter without a default is required: a task that leaves it out is refused
when its TaskCost is built, as is a parameter the term does not take. A parameter given as a PiecewiseLinear is a
time-varying reference: it is evaluated at the rollout's times ([T]) before the term sees it; one given as
PerEpisode (a batch of episodes, each its own value) becomes [N, T], each rollout its episode's reference.
In a batch of episodes the context's fields have a leading rollout axis (start_qpos [N, nq], command [N, 3],
prior_targets [N, T, J]): a term that indexes them from the last axis (``ctx.start_qpos[..., 1:2]``) serves both.
A TaskCost sums weight x term over steps (or takes the last step of a terminal term). No term: pure RL.
"""
from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import torch

from rgb_warp.backends.base import Rollout
from rgb_warp.options import is_number
from rgb_warp.schedules import PerEpisode, PiecewiseLinear

CostFn = Callable[..., torch.Tensor]
COST_TERMS: dict[str, CostFn] = {}
COST_CHECKS: dict[str, Callable[[dict], None]] = {}
COST_STEP = 0.002  # [s] running costs are per this much horizon (see TaskCost.__call__)


@dataclass
class CostContext:
    """Inputs of a cost term besides the rollout, on the planner's device (refreshed by the planner each plan).

    start_qpos: [nq] the episode's initial state (e.g. the straight walk's lateral reference);
    command: [3] the (vx, vy, wz) the prior was given for this plan; prior_targets: [T, J] the prior's
    (un-refined) joint targets over the horizon; kp, kd, effort_limit: [J] the PD gains and torque limits;
    drift: [2] the pelvis' world-frame horizontal velocity averaged over the last ~0.5 s (None where the caller
    has none); pushed: [1] 1.0 while the robot recovers from a push (the recovery gate's RecoveryGate.pushed: from
    the push until its noise hold after the gate closed), else 0.0 (None where the caller has none). A planner of
    a batch of episodes gives start_qpos, command, prior_targets, drift and pushed per rollout ([N, .])."""

    start_qpos: torch.Tensor
    command: torch.Tensor
    prior_targets: torch.Tensor
    kp: torch.Tensor
    kd: torch.Tensor
    effort_limit: torch.Tensor
    drift: torch.Tensor | None = None
    pushed: torch.Tensor | None = None


def register(name: str, replace: bool = False, check: Callable[[dict], None] | None = None):
    """Register ``fn(rollout, ctx, **params) -> [N, T]`` as a cost term (``replace``: over an existing name);
    ``check(params)`` raises ValueError for values the term cannot take (called when a task is built, with the
    term's defaults filled in)."""
    def decorator(fn: CostFn) -> CostFn:
        if name in COST_TERMS and not replace and COST_TERMS[name] is not fn:
            raise ValueError(f"cost term {name!r} is already registered (pass replace=True to override it)")
        COST_TERMS[name] = fn
        COST_CHECKS.pop(name, None)
        if check is not None:
            COST_CHECKS[name] = check
        return fn

    return decorator


def term_parameters(name: str) -> tuple[frozenset[str], frozenset[str]]:
    """(required, optional) parameter names of a registered term (its keywords after rollout and ctx)."""
    params = list(inspect.signature(COST_TERMS[name]).parameters.values())[2:]
    required = frozenset(p.name for p in params if p.default is inspect.Parameter.empty)
    return required, frozenset(p.name for p in params) - required


def term_defaults(name: str) -> dict:
    """The default values of a registered term's optional parameters."""
    params = list(inspect.signature(COST_TERMS[name]).parameters.values())[2:]
    return {p.name: p.default for p in params if p.default is not inspect.Parameter.empty}


def beyond_deadband(offset: torch.Tensor, deadband: float) -> torch.Tensor:
    """The part of ``offset`` beyond +-deadband (0 within it), with the offset's sign."""
    return torch.sign(offset) * torch.relu(offset.abs() - deadband)


def wrap_angle(x: torch.Tensor) -> torch.Tensor:
    return torch.remainder(x + math.pi, 2 * math.pi) - math.pi


def base_yaw(qpos: torch.Tensor) -> torch.Tensor:
    w, x, y, z = qpos[..., 3], qpos[..., 4], qpos[..., 5], qpos[..., 6]
    return torch.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def world_yaw_rate(qpos: torch.Tensor, qvel: torch.Tensor) -> torch.Tensor:
    """The pelvis' angular velocity about the world z axis [rad/s] (a free joint's qvel[3:6] is in its body frame)."""
    w, x, y, z = qpos[..., 3], qpos[..., 4], qpos[..., 5], qpos[..., 6]
    return (2 * (x * z - w * y) * qvel[..., 3] + 2 * (y * z + w * x) * qvel[..., 4]
            + (1 - 2 * (x * x + y * y)) * qvel[..., 5])


# Why task errors saturate: the weights exp(-(S - S_min)/lambda) are as sharp as the samples' costs are spread,
# and a quadratic cost's spread grows with the error. After a push or a spin (0.5 m, 90 deg off) the weighting
# turned greedy (one sample takes all) and its corrections violent (0.5-1.1 rad at a joint), which tipped the robot
# over where the prior alone walked on. Beyond ``saturation`` the cost grows linearly, so a large error weighs the
# samples no more sharply than an error of about ``saturation`` does.
TASK_SATURATION = 0.1  # [m] lateral, [rad] heading: FastSAC's walk errors (0.02 m, 0.1 deg) stay quadratic

# Why the heading term also sees the yaw rate: over 20 ms a yaw-joint correction barely turns the pelvis, so the heading
# error cannot tell the samples apart, but the yaw rate it starts shows at once. After a push the warm-started plans
# drove both hip-yaw and the waist-yaw joints 0.3 rad the same way and the pelvis spun at 170 deg/s to 47 deg off,
# walking on away from its lane; the gait itself turns the pelvis at 0.11-0.15 rad/s RMS, 0.7 at most (pure RL).
# Off by default: at 0.5 rad/s it halved that spin, but the paper's walk read 0.0256 instead of 0.0228 m.
MAX_YAW_RATE = None  # [rad/s] beyond the command's yaw rate
YAW_RATE_WEIGHT = 0.01  # per (rad/s)^2, relative to the term's weight per rad^2


def saturated(squared_error: torch.Tensor, scale: float | None) -> torch.Tensor:
    """The pseudo-Huber 2 s^2 (sqrt(1 + c / s^2) - 1) of a squared error c with scale s: c for errors well under s,
    2 s |error| far beyond; ``scale`` None: c itself. Computed as 2 c / (sqrt(1 + c / s^2) + 1), the same value
    without the cancellation of sqrt(1 + x) - 1, which in float32 rounds errors under ~0.1 mm (s 0.1 m) to steps
    of their size and so hides the cost differences between samples near the reference."""
    if scale is None:
        return squared_error
    return 2 * squared_error / (torch.sqrt(1 + squared_error / scale ** 2) + 1)


def _check_saturation(term: str, params: dict) -> None:
    scale = params["saturation"]
    if scale is not None and not (is_number(scale) and 0 < scale < math.inf):
        raise ValueError(f"cost term {term!r}: saturation must be a number > 0 (or None: quadratic), got {scale!r}")


# Why the lateral error is taken ahead at the drift: over a 0.02 s horizon the lateral cost rewards speed toward
# the line and nothing slows the robot before it arrives, so after a lane change RGB reached its lane still
# stepping sideways at the gait's fastest, and a push the same way then felled it (5 of 5, where the prior alone,
# handed the robot 0.5 s before the push, fell in none). Shifted by where the average velocity carries the pelvis
# in ``drift_lookahead`` s, the planner stops pushing toward a line the robot is already drifting onto. The average
# (~0.5 s) leaves the gait's sway out: the instantaneous velocity instead made the planner fight the sway.
DRIFT_LOOKAHEAD = 0.5  # [s]


def _check_lateral(params: dict) -> None:
    _check_saturation("lateral_position", params)
    lookahead = params["drift_lookahead"]
    if not (is_number(lookahead) and 0 <= lookahead < math.inf):
        raise ValueError(f"cost term 'lateral_position': drift_lookahead must be a number >= 0 [s], got {lookahead!r}")


@register("lateral_position", check=_check_lateral)
def lateral_position(rollout: Rollout, ctx: CostContext, y_des=None, saturation=TASK_SATURATION,
                     drift_lookahead=DRIFT_LOOKAHEAD) -> torch.Tensor:
    """(y + drift_lookahead x drift_y - y_des)^2, ``saturated`` beyond ``saturation`` [m]; y_des defaults to the
    episode's start y, drift_y is the pelvis' average lateral velocity (CostContext.drift)."""
    ref = ctx.start_qpos[..., 1:2] if y_des is None else y_des
    y = rollout.qpos[..., 1]
    if drift_lookahead:
        if ctx.drift is None:
            raise ValueError("cost term 'lateral_position': drift_lookahead > 0 needs the pelvis' drift velocity "
                             "in the cost context (CostContext.drift)")
        y = y + drift_lookahead * ctx.drift[..., 1:2]
    return saturated((y - ref) ** 2, saturation)


def _check_heading(params: dict) -> None:
    _check_saturation("heading", params)
    lookahead, deadband, max_angle = params["lookahead"], params["deadband"], params["max_angle"]
    if lookahead is not None and not (is_number(lookahead) and 0 < lookahead < math.inf):
        raise ValueError(f"cost term 'heading': lookahead must be a finite number > 0 [m] (or None: off), "
                         f"got {lookahead!r}")
    if not (is_number(deadband) and 0 <= deadband < math.inf):
        raise ValueError(f"cost term 'heading': deadband must be a finite number >= 0 [m], got {deadband!r}")
    if not (is_number(max_angle) and 0 < max_angle <= math.pi / 2):
        raise ValueError(f"cost term 'heading': max_angle must be a number in (0, pi/2] [rad], got {max_angle!r}")
    if not isinstance(params["rate_after_push"], bool):
        raise ValueError(f"cost term 'heading': rate_after_push must be True or False, "
                         f"got {params['rate_after_push']!r}")
    max_rate, rate_weight = params["max_rate"], params["rate_weight"]
    if max_rate is not None and not (is_number(max_rate) and 0 <= max_rate < math.inf):
        raise ValueError(f"cost term 'heading': max_rate must be a finite number >= 0 [rad/s] (or None: off), "
                         f"got {max_rate!r}")
    if not (is_number(rate_weight) and 0 <= rate_weight < math.inf):
        raise ValueError(f"cost term 'heading': rate_weight must be a finite number >= 0, got {rate_weight!r}")


@register("heading", check=_check_heading)
def heading(rollout: Rollout, ctx: CostContext, yaw_des=0.0, lookahead=None, deadband=0.2, max_angle=math.pi / 2,
            y_line=None, saturation=TASK_SATURATION, max_rate=MAX_YAW_RATE, rate_weight=YAW_RATE_WEIGHT,
            rate_after_push=False) -> torch.Tensor:
    """wrap(yaw - yaw_ref)^2 (``saturated`` beyond ``saturation`` [rad]), yaw_ref = yaw_des, or with ``lookahead``
    [m] (line-of-sight guidance, walks along x) yaw_des - atan(e / lookahead), at most ``max_angle`` [rad], e the
    current offset from the line y = y_line (default the start y) beyond ``deadband`` [m]: far off the line the
    walker heads back to it, which a 0.02 s horizon's lateral cost cannot ask for; within the deadband the
    reference is yaw_des. Plus ``rate_weight`` x (|w_z - wz| - ``max_rate``)_+^2, w_z the pelvis' world yaw rate
    and wz the command's [rad/s] (``max_rate`` None: off), with ``rate_after_push`` only while the robot recovers
    from a push (CostContext.pushed): see MAX_YAW_RATE."""
    if lookahead is not None:
        line = ctx.start_qpos[..., 1:2] if y_line is None else y_line
        offset = rollout.qpos0[..., 1:2] - line  # the plan's start state: one reference over the short horizon
        beyond = beyond_deadband(offset, deadband)
        yaw_des = yaw_des - torch.atan(beyond / lookahead).clamp(-max_angle, max_angle)
    cost = saturated(wrap_angle(base_yaw(rollout.qpos) - yaw_des) ** 2, saturation)
    if max_rate is None or rate_weight == 0:
        return cost
    excess = (world_yaw_rate(rollout.qpos, rollout.qvel) - ctx.command[..., 2:3]).abs() - max_rate
    penalty = rate_weight * torch.relu(excess) ** 2
    if rate_after_push:
        if ctx.pushed is None:
            raise ValueError("cost term 'heading': rate_after_push needs to know whether the robot recovers from a "
                             "push (CostContext.pushed)")
        penalty = torch.where(ctx.pushed > 0, penalty, torch.zeros_like(penalty))
    return cost + penalty


@register("base_height")
def base_height(rollout: Rollout, ctx: CostContext, z_des) -> torch.Tensor:
    """(z - z_des)^2; z_des a number or a reference over time (PiecewiseLinear)."""
    return (rollout.qpos[..., 2] - z_des) ** 2


@register("velocity_tracking")
def velocity_tracking(rollout: Rollout, ctx: CostContext, command=None) -> torch.Tensor:
    """||v_xy (heading frame) - (vx, vy)||^2; (vx, vy) defaults to the command the prior was given."""
    target = ctx.command if command is None else torch.as_tensor(command, dtype=rollout.qvel.dtype,
                                                                 device=rollout.qvel.device)
    yaw = base_yaw(rollout.qpos)
    c, s = torch.cos(yaw), torch.sin(yaw)
    vx, vy = rollout.qvel[..., 0], rollout.qvel[..., 1]
    forward, lateral = c * vx + s * vy, -s * vx + c * vy
    return (forward - target[..., 0:1]) ** 2 + (lateral - target[..., 1:2]) ** 2


@register("fall")
def fall(rollout: Rollout, ctx: CostContext, min_height=0.55, max_tilt=0.6) -> torch.Tensor:
    """1 where the pelvis is below ``min_height`` [m] or tilted more than ``max_tilt`` [rad] from upright, else 0:
    a penalty a long horizon can see coming (running, or terminal on the horizon's last state)."""
    qx, qy = rollout.qpos[..., 4], rollout.qpos[..., 5]
    up = 1 - 2 * (qx * qx + qy * qy)  # the pelvis z axis' world z component: cos(tilt)
    return ((rollout.qpos[..., 2] < min_height) | (up < math.cos(max_tilt))).to(rollout.qpos.dtype)


@register("prior_distance")
def prior_distance(rollout: Rollout, ctx: CostContext) -> torch.Tensor:
    """||u - u_prior||^2 over the joints: keeps samples near the RL prior's targets (prior in the loop: each
    rollout's own policy targets, so this is the residual's size)."""
    prior = ctx.prior_targets if rollout.prior_targets is None else rollout.prior_targets
    return ((rollout.targets - prior) ** 2).sum(-1)


@register("torque_limit")
def torque_limit(rollout: Rollout, ctx: CostContext, margin=0.9) -> torch.Tensor:
    """Squared excess of the PD torque over margin x effort limit, summed over joints."""
    N = rollout.qpos.shape[0]
    q_prev = torch.cat([rollout.qpos0[..., None, 7:].expand(N, 1, -1), rollout.qpos[:, :-1, 7:]], 1)
    v_prev = torch.cat([rollout.qvel0[..., None, 6:].expand(N, 1, -1), rollout.qvel[:, :-1, 6:]], 1)
    tau = ctx.kp * (rollout.targets - q_prev) - ctx.kd * v_prev
    return (torch.relu(tau.abs() - margin * ctx.effort_limit) ** 2).sum(-1)


@dataclass
class CostTerm:
    name: str
    weight: float
    params: dict = field(default_factory=dict)
    terminal: bool = False
    _tensors: dict = field(default_factory=dict, repr=False, compare=False)  # sequence params on each device

    def __post_init__(self):
        if self.name not in COST_TERMS:
            raise ValueError(f"unknown cost term {self.name!r}; registered: {sorted(COST_TERMS)}")
        if not math.isfinite(self.weight) or self.weight < 0:
            raise ValueError(f"cost term {self.name!r}: weight must be finite and >= 0, got {self.weight}")
        required, optional = term_parameters(self.name)
        unknown = set(self.params) - required - optional
        if unknown:
            raise ValueError(f"cost term {self.name!r} has no parameter {sorted(unknown)}; it takes "
                             f"{sorted(required | optional) or 'none'}")
        missing = required - set(self.params)
        if missing:
            raise ValueError(f"cost term {self.name!r} needs parameter(s) {sorted(missing)}")
        if self.name in COST_CHECKS:
            COST_CHECKS[self.name]({**term_defaults(self.name), **self.params})

    def evaluate(self, rollout: Rollout, ctx: CostContext) -> torch.Tensor:
        """[N, T] per-step cost, time-varying parameters evaluated at the rollout's times."""
        return COST_TERMS[self.name](rollout, ctx, **{k: self._value(k, v, rollout) for k, v in self.params.items()})

    def _value(self, name: str, value, rollout: Rollout):
        if isinstance(value, (PiecewiseLinear, PerEpisode)):
            return value(rollout.time)
        if isinstance(value, (list, tuple)):  # e.g. a command: a device tensor made once (no copy per plan, none
            key = (name, rollout.qpos.device, rollout.qpos.dtype)  # inside a captured CUDA graph)
            if key not in self._tensors:
                self._tensors[key] = torch.tensor(value, dtype=rollout.qpos.dtype, device=rollout.qpos.device)
            return self._tensors[key]
        return value


@dataclass
class TaskCost:
    terms: list[CostTerm] = field(default_factory=list)

    @classmethod
    def from_spec(cls, spec: dict) -> TaskCost:
        """{"name": weight} or {"name": {"weight": w, "terminal": bool, ...params}}."""
        terms = []
        for name, value in spec.items():
            if isinstance(value, dict):
                value = dict(value)
                if "weight" not in value:
                    raise ValueError(f"cost term {name!r}: a dict spec needs a 'weight'")
                weight, terminal = value.pop("weight"), value.pop("terminal", False)
                if not isinstance(weight, (int, float)) or not isinstance(terminal, bool):
                    raise ValueError(f"cost term {name!r}: weight must be a number and terminal a bool, got "
                                     f"{weight!r}, {terminal!r}")
                weight = float(weight)
                terms.append(CostTerm(name, weight, value, terminal))
            elif isinstance(value, (int, float)):
                terms.append(CostTerm(name, float(value)))
            else:
                raise ValueError(f"cost term {name!r}: expected a weight or a dict, got {value!r}")
        return cls(terms)

    @property
    def empty(self) -> bool:
        return not any(t.weight > 0 for t in self.terms)

    def __call__(self, rollout: Rollout, ctx: CostContext) -> torch.Tensor:
        """Total cost S [N]: running terms summed over steps, terminal terms on the last state.

        A running term counts per COST_STEP of horizon (the paper's 0.002 s physics step): a coarser rollout
        (5 x 0.004 s) gives the same S for the same trajectory, so the temperature keeps its meaning."""
        step_weight = rollout.dt / COST_STEP
        total = torch.zeros(rollout.qpos.shape[0], dtype=rollout.qpos.dtype, device=rollout.qpos.device)
        for term in self.terms:
            if term.weight == 0:
                continue
            per_step = term.evaluate(rollout, ctx)
            total = total + term.weight * (per_step[:, -1] if term.terminal else step_weight * per_step.sum(dim=1))
        return total
