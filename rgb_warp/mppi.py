"""Knot-based MPPI around a prior (torch): sampling, rollouts, importance weights, knot update."""
from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch

from rgb_warp import spline
from rgb_warp.backends.base import Rollout, RolloutBackend, SimState, StartStates, per_rollout
from rgb_warp.costs import CostContext
from rgb_warp.options import fraction, is_number, nonnegative, option, positive, positive_or_none
from rgb_warp.prior import POLICY_DT, planar_speed, standing_mask
from rgb_warp.rollout_prior import (
    COMMAND_CHANNELS,
    PriorContext,
    RolloutPrior,
    chunk_steps,
    closed_loop_rollout,
    policy_steps,
)
from rgb_warp.sampling import NOISE_KINDS, GaussianKnotSampler

LEG_JOINT_WORDS = ("hip", "knee", "ankle")
TEMPERATURE_MODES = ("absolute", "spread")
CARRY_JOINTS = ("all", "legs", "upper")
CARRY_WHEN = ("always", "standing")


def _is_leg(joint_name: str) -> bool:
    return any(w in joint_name for w in LEG_JOINT_WORDS)


def _joints(text: str):
    return text if text in ("all", "legs", "none") else [j.strip() for j in text.split(",")]


COMMAND_OFFSET_LIMIT = 0.5  # [m/s, m/s, rad/s] the planner's command offsets stay within +- this


@dataclass(frozen=True)
class MPPIConfig:
    num_samples: int = option(128, flags=("--num-samples", "-N"), parse=positive(int),
                              help="N, including the un-perturbed prior")
    horizon: float = option(0.02, parse=positive(float), help="[s]")
    num_knots: int = option(2, flags=("--knots",), parse=positive(int), help="H")
    interpolation: str = option("cubic", choices=spline.KINDS)
    sigma: float | Sequence[float] = option(0.2, parse=positive(float), help="knot noise std [rad], all sampled joints")
    leg_sigma: float | None = option(None, parse=positive(float),
                                     help="[rad] knot noise std of the sampled leg joints (hip, knee, ankle) "
                                          "instead of sigma; unset: sigma")
    # the legs' noise while the task commands a walk: at 0.2 rad it left FastSAC's walking gait fragile to a push from
    # behind (slow walk, 40 N s at mid-stride: 2 of 5 survived, the prior alone from the push on 0 of 5, pure RL 5 of
    # 5; at 0.1: 5 of 5), but at 0.1 on every walk PPO's 1 m/s walks lost the survival after 40 N s pushes that the
    # planner's leg noise gave them; hence 0.1 at slow walks, growing to sigma at walk_leg_full_speed. Standing the
    # legs keep sigma
    walk_leg_sigma: float | None = option(0.1, parse=positive_or_none,
                                          help="[rad] knot noise std of the sampled leg joints while the task's "
                                               "command is a walk (not standing); none: as standing")
    walk_leg_full_speed: float | None = option(1.0, parse=positive_or_none,
                                               help="[m/s] with --walk-leg-sigma: the walking legs' noise grows "
                                                    "with the task's commanded speed, reaching the legs' sigma at "
                                                    "this speed, never below --walk-leg-sigma; none: fixed")
    # mirrored: +-e pairs (antithetic), which leave no random jitter on the executed targets in directions the
    # costs do not see (measured: the walk keeps the prior's speed); independent: the paper's
    noise: str = option("mirrored", choices=NOISE_KINDS, help="knot noise: +-e pairs (mirrored) or independent")
    temperature: float = option(0.01, flags=("--temperature", "--lambda"), parse=positive(float), help="lambda")
    # "absolute": lambda as given (the paper); "spread": lambda x std of the finite costs of each plan,
    # which keeps the weighting's sharpness independent of the cost scale of a task
    temperature_mode: str = option("absolute", choices=TEMPERATURE_MODES,
                                   help="spread: lambda is multiplied by the std of each plan's sample costs")
    # robustness (the default): sigma adapts so that the weights' effective sample size stays near this fraction
    # of N, never above the configured sigma; 0: the paper's fixed sigma. See GaussianKnotSampler.
    ess_target: float = option(0.3, parse=float, help="adaptive sigma: target ESS as a fraction of N (0: fixed)")
    ess_rate: float = option(0.05, parse=positive(float), help="adaptive sigma: exponent of (ESS/target) per plan")
    iterations: int = option(1, parse=positive(int), help="MPPI updates per plan")
    joints: str | Sequence[str] = option("all", parse=_joints,
                                         help="sampled joints: 'all', 'legs', 'none' or comma-separated names")
    # beyond the paper: each rollout runs the policy on its own state every 0.02 s, the knots are residuals on
    # its targets (rgb_warp.rollout_prior); plans start at the prior's steps
    prior_in_loop: bool = option(False, help="closed-loop prior rollouts: the policy runs inside every rollout "
                                             "and the sampled knots are residuals (use with a long --horizon)")
    # prior in the loop: the knots also carry offsets on the command (vx, vy, wz) the policy is given
    command_sigma: float = option(0.0, parse=nonnegative,
                                  help="prior in the loop: std of command-offset knots (vx, vy [m/s], wz [rad/s])")
    # beyond the paper: when the prior steps on (every 20 ms) the next plan's mean is the new prior target plus this
    # share of the last plan's correction, instead of the new target alone (0: the paper's reset). The corrections
    # then stop restarting from zero every policy period (smoother targets); the legs' carried correction was
    # measured to turn and slow PPO's walk, hence 'upper'
    carry: float = option(0.0, parse=fraction,
                          help="at each new prior target, the share of the last plan's correction the next plan's "
                               "mean keeps (0: the mean restarts at the prior's target)")
    carry_joints: str = option("upper", choices=CARRY_JOINTS,
                               help="the joints whose correction --carry keeps: all, legs, or upper (all but the legs)")
    carry_when: str = option("always", choices=CARRY_WHEN,
                             help="when --carry keeps it: always, or only while the task's command is zero (standing)")
    seed: int = 0  # the planner's noise stream (the run's seed, set per episode)

    def __post_init__(self):
        if self.num_samples < 1:
            raise ValueError(f"num_samples (N) must be >= 1, got {self.num_samples}")
        if not (self.horizon > 0 and math.isfinite(self.horizon)):
            raise ValueError(f"horizon must be > 0 s, got {self.horizon}")
        if self.num_knots < 1:
            raise ValueError(f"num_knots (H) must be >= 1, got {self.num_knots}")
        if self.interpolation not in spline.KINDS:
            raise ValueError(f"interpolation must be one of {spline.KINDS}, got {self.interpolation!r}")
        sigmas = list(np.atleast_1d(np.asarray(self.sigma, dtype=object)))  # object: a bool stays a bool
        if not sigmas or not all(is_number(s) and math.isfinite(s) and s > 0 for s in sigmas):  # True is no 1 rad
            raise ValueError(f"sigma must be > 0 (scalar or per joint), got {self.sigma}")
        if self.leg_sigma is not None and not (is_number(self.leg_sigma) and 0 < self.leg_sigma < math.inf):
            raise ValueError(f"leg_sigma must be a finite number > 0 (or None: sigma), got {self.leg_sigma!r}")
        if self.walk_leg_sigma is not None and not (is_number(self.walk_leg_sigma)
                                                    and 0 < self.walk_leg_sigma < math.inf):
            raise ValueError(f"walk_leg_sigma must be a finite number > 0 (or None: as standing), got "
                             f"{self.walk_leg_sigma!r}")
        if self.walk_leg_full_speed is not None:
            if not (is_number(self.walk_leg_full_speed) and 0 < self.walk_leg_full_speed < math.inf):
                raise ValueError(f"walk_leg_full_speed must be a finite speed > 0 m/s (or None: fixed), got "
                                 f"{self.walk_leg_full_speed!r}")
        if not (self.temperature > 0 and math.isfinite(self.temperature)):
            raise ValueError(f"temperature (lambda) must be > 0, got {self.temperature}")
        if self.noise not in NOISE_KINDS:
            raise ValueError(f"noise must be one of {NOISE_KINDS}, got {self.noise!r}")
        if self.temperature_mode not in TEMPERATURE_MODES:
            raise ValueError(f"temperature_mode must be one of {TEMPERATURE_MODES}, got {self.temperature_mode!r}")
        if self.iterations < 1:
            raise ValueError(f"iterations must be >= 1, got {self.iterations}")
        if not (self.command_sigma >= 0 and math.isfinite(self.command_sigma)):
            raise ValueError(f"command_sigma must be >= 0, got {self.command_sigma}")
        if self.prior_in_loop and self.horizon < 2 * POLICY_DT - 1e-9:
            raise ValueError(f"prior_in_loop needs a horizon of at least two policy periods ({2 * POLICY_DT} s) for "
                             f"the policy to run inside the rollouts; got {self.horizon} s")
        if self.joints == "none" and self.command_sigma == 0:
            raise ValueError("nothing to sample: joints 'none' and command_sigma 0")
        if self.command_sigma > 0 and not self.prior_in_loop:
            raise ValueError("command_sigma samples the command of the prior inside the rollouts: it needs "
                             "prior_in_loop")
        if not 0.0 <= self.ess_target < 1.0:
            raise ValueError(f"ess_target must be a fraction of N in [0, 1), got {self.ess_target}")
        if not (is_number(self.carry) and 0.0 <= self.carry <= 1.0):
            raise ValueError(f"carry must be a share in [0, 1], got {self.carry!r}")
        if self.carry_joints not in CARRY_JOINTS:
            raise ValueError(f"carry_joints must be one of {CARRY_JOINTS}, got {self.carry_joints!r}")
        if self.carry_when not in CARRY_WHEN:
            raise ValueError(f"carry_when must be one of {CARRY_WHEN}, got {self.carry_when!r}")
        if self.carry > 0 and self.prior_in_loop:
            raise ValueError("carry keeps a correction across the prior's steps; prior in the loop the knots are "
                             "residuals on a new prior target every plan (measured: carried residuals random-walk)")

    def check_warm_start(self, warm_start: bool) -> None:
        """carry starts a plan from the previous one: a loop without warm starts cannot keep it."""
        if self.carry > 0 and not warm_start:
            raise ValueError("carry keeps a plan's correction for the next plan's mean: it needs warm_start")

    def horizon_steps(self, dt: float) -> int:
        steps = int(round(self.horizon / dt))
        if steps < 1 or self.horizon < dt * (1 - 1e-9):
            raise ValueError(f"horizon {self.horizon} s is shorter than one physics step ({dt} s)")
        return steps

    def joint_indices(self, joint_names: Sequence[str]) -> list[int]:
        if self.joints == "all":
            return list(range(len(joint_names)))
        if self.joints == "none":
            return []
        if self.joints == "legs":
            return [i for i, n in enumerate(joint_names) if _is_leg(n)]
        unknown = [j for j in self.joints if j not in joint_names]
        if unknown:
            raise ValueError(f"unknown joint names in MPPIConfig.joints: {unknown}")
        return [list(joint_names).index(j) for j in self.joints]


def _finite_std(costs: torch.Tensor, finite: torch.Tensor) -> torch.Tensor:
    n = finite.sum(-1, keepdim=True).clamp_min(1)
    mean = torch.where(finite, costs, 0.0).sum(-1, keepdim=True) / n
    return torch.sqrt(torch.where(finite, (costs - mean) ** 2, 0.0).sum(-1, keepdim=True) / n).clamp_min(1e-12)


def importance_weights(costs: torch.Tensor, temperature: float, mode: str = "absolute") -> torch.Tensor:
    """softmax(-(S - S_min)/lambda) over the last axis (the samples; leading axes: episodes), computed stably and
    without host syncs.

    Non-finite costs get zero weight; if every cost is non-finite, all weights are zero.
    mode "spread": lambda is scaled by the standard deviation of the finite costs.
    """
    finite = torch.isfinite(costs)
    if mode == "spread":
        temperature = temperature * _finite_std(costs, finite)
    s_min = torch.where(finite, costs, torch.inf).amin(-1, keepdim=True)
    logits = torch.where(finite, -(costs - s_min) / temperature, -torch.inf)
    return torch.nan_to_num(torch.softmax(logits, dim=-1), nan=0.0)


class MPPIUpdate:
    """The update rule: importance weights of the costs, mean + sum_n w_n eps_n (the seam for new rules:
    any object with ``weights(costs [N]) -> [N]`` and ``step(weights, eps [N, H, J]) -> [H, J]``; this one is
    also ``batched``: leading episode axes pass through)."""

    batched = True

    def __init__(self, temperature: float, mode: str = "absolute"):
        self.temperature, self.mode = temperature, mode

    def weights(self, costs: torch.Tensor) -> torch.Tensor:
        return importance_weights(costs, self.temperature, self.mode)

    def step(self, weights: torch.Tensor, eps: torch.Tensor) -> torch.Tensor:
        if weights.dim() > 1 and weights.shape[0] > 1 and weights.device.type == "cpu":
            # episode by episode on the CPU: a batched product can round each episode differently (~1e-9) from
            # the one-episode call (AVX2 BLAS), which the walk amplifies: a batch would not equal its episodes
            return torch.cat([self.step(w, e) for w, e in zip(weights.split(1), eps.split(1))])
        return torch.einsum("...n,...nhj->...hj", weights, eps)


def per_episode(fn, *batches: torch.Tensor) -> torch.Tensor:
    """fn applied to a batch of episodes: at once where fn is ``batched``, else episode by episode."""
    if getattr(fn, "batched", False) or getattr(getattr(fn, "__self__", None), "batched", False):
        return fn(*batches)
    return torch.stack([fn(*rows) for rows in zip(*batches)])


@dataclass
class Plan:
    """A time-stamped plan on the host: refined knots over [t0, t0 + horizon] and the prior's target it refines."""

    t0: float
    knots: torch.Tensor  # [H, D] refined: the joints' targets (prior in the loop: then 3 command offsets)
    knot_times: torch.Tensor  # [H] relative to t0
    kind: str
    prior_target: np.ndarray  # [J] the prior's target this plan (and its warm-start chain) refines
    prior_step: int = 0  # which of the prior's targets that is (its generation)
    costs: torch.Tensor | None = None  # [N] of the last iteration
    ess: float = float("nan")
    num_diverged: int = 0
    all_diverged: bool = False

    def targets(self, t: float, dt: float, steps: int) -> np.ndarray:
        """The refined targets at t + k dt for k < steps (held past the last knot), [steps, J] float64: a table
        the world's 500 Hz loop indexes without touching torch."""
        return self._eval([t - self.t0 + k * dt for k in range(steps)]).numpy().astype(float)

    def shifted_knots(self, t: float) -> torch.Tensor:
        """This plan's refined knots moved to start at absolute time t (a warm start)."""
        return self._eval([t - self.t0 + k for k in self.knot_times.double().tolist()])

    def _eval(self, times: list[float]) -> torch.Tensor:
        W = _host_matrix(tuple(self.knot_times.double().tolist()), tuple(round(t, 9) for t in times), self.kind,
                         self.knots.dtype)
        return W @ self.knots  # [K, H] @ [H, J]: spline.interpolate for one plan, without einsum's overhead


@functools.lru_cache(maxsize=1024)
def _host_matrix(knot_times: tuple, times: tuple, kind: str, dtype: torch.dtype) -> torch.Tensor:
    """Interpolation matrices for host-side plan evaluation, cached: the loops ask at the same few offsets
    (multiples of the physics step) over and over, and building one costs ~30 tiny torch ops."""
    to = lambda x: torch.tensor(x, dtype=torch.float64)
    return spline.interpolation_matrix(to(knot_times), to(times), kind).to(dtype)


@dataclass
class PlannerStats:
    plans: int = 0
    all_diverged_events: int = 0
    diverged_rollouts: int = 0  # including overflowed ones
    overflowed_rollouts: int = 0  # contact/constraint buffer overflow (MuJoCo Warp)
    ess: list[float] = field(default_factory=list)
    sigma_scale: list[float] = field(default_factory=list)  # an adaptive sampler's noise scale after each plan

    def merged(self, other: PlannerStats) -> PlannerStats:
        return PlannerStats(self.plans + other.plans, self.all_diverged_events + other.all_diverged_events,
                            self.diverged_rollouts + other.diverged_rollouts,
                            self.overflowed_rollouts + other.overflowed_rollouts, self.ess + other.ess,
                            self.sigma_scale + other.sigma_scale)


CostCallable = Callable[[Rollout, CostContext], torch.Tensor]


@dataclass(frozen=True)
class Gains:
    """PD gains and effort limits [J] of the robot the planner's costs see (CostContext)."""

    kp: Sequence[float]
    kd: Sequence[float]
    effort_limit: Sequence[float]


class KnotMPPI:
    """One plan: sample N knot sequences around the mean knots, roll out, weight, update.

    The cost is bound when the planner is built: with a backend that can capture (MuJoCo Warp on CUDA) the
    whole iteration (noise, spline, rollout, cost, weights, update) is captured as one CUDA graph on the first
    plan and replayed after. Per plan one host->device copy of the inputs (mean knots, prior knots, command)
    and of the start state, one device->host copy of the result.

    ``seeds``: a batch of E episodes planned together (default: one, ``config.seed``): the backend rolls out
    E x N worlds (built with num_starts E), each episode its own noise stream, weights and update
    (``plan_batch``: device tensors in and out, no host sync).
    """

    def __init__(self, config: MPPIConfig, backend: RolloutBackend, joint_names: Sequence[str],
                 joint_range: torch.Tensor, cost: CostCallable, gains: Gains | None = None,
                 sampler=None, update=None, capture_plan: bool = True, rollout_prior: RolloutPrior | None = None,
                 seeds: Sequence[int] | None = None):
        self.config = config
        self.backend = backend
        self.cost = cost
        self.device = backend.device
        self.horizon_steps = config.horizon_steps(backend.timestep)
        seeds = [config.seed] if seeds is None else list(seeds)
        E = self.num_episodes = len(seeds)
        if E < 1 or backend.num_starts != E or backend.num_samples != E * config.num_samples \
                or backend.horizon_steps != self.horizon_steps:
            raise ValueError(f"backend built for {backend.num_starts} start state(s), {backend.num_samples} "
                             f"rollouts, T={backend.horizon_steps}; the planner asks {E} x N={config.num_samples}, "
                             f"T={self.horizon_steps}")
        if rollout_prior is not None and E > 1:
            raise ValueError("the prior-in-the-loop mode plans one episode at a time (no batch of episodes)")
        J = len(joint_names)
        if tuple(joint_range.shape) != (J, 2):
            raise ValueError(f"joint_range has shape {tuple(joint_range.shape)}, expected ({J}, 2)")
        sampled = torch.tensor(config.joint_indices(joint_names), dtype=torch.long)
        if np.ndim(config.sigma) != 0 and len(config.sigma) != len(sampled):
            raise ValueError(f"sigma has {len(config.sigma)} values for {len(sampled)} sampled joints")
        # knot channels: the joints' targets; prior in the loop also offsets on the policy's command (vx, vy, wz)
        self.num_joints = J
        D = J + COMMAND_CHANNELS if config.prior_in_loop else J
        sigma = torch.zeros(D, device=self.device)
        sigma[sampled] = torch.as_tensor(config.sigma, dtype=torch.float32, device=self.device).expand(len(sampled))
        legs = [i for i in sampled.tolist() if _is_leg(joint_names[i])]
        if config.leg_sigma is not None:
            sigma[legs] = config.leg_sigma
        sigma[J:] = config.command_sigma
        # while walking the default sampler's leg noise is scaled to walk_leg_sigma (a custom sampler keeps its own)
        self._walk_noise = None
        if sampler is None and config.walk_leg_sigma is not None and legs:
            self._walk_noise = torch.ones(D, device=self.device)
            self._walk_noise[legs] = config.walk_leg_sigma / sigma[legs]
        carried = [i for i, n in enumerate(joint_names)
                   if config.carry_joints == "all" or _is_leg(n) == (config.carry_joints == "legs")]
        share = torch.zeros(D)  # per knot channel: config.carry or 0; on the host for the host's plans, and here
        share[carried] = config.carry
        self._carry_share = {"cpu": share, torch.device(self.device).type: share.to(self.device)}
        self.generators = [torch.Generator(device=self.device).manual_seed(seed) for seed in seeds]
        self.generator = self.generators[0]
        if sampler is None:
            sampler = GaussianKnotSampler(sigma, config.num_samples, self.generators,
                                          config.ess_target * config.num_samples, config.ess_rate,
                                          noise=config.noise)
        self.sampler = sampler
        if update is None:
            update = MPPIUpdate(config.temperature, config.temperature_mode)
        self.update = update
        offset_limit = torch.full((D - J,), COMMAND_OFFSET_LIMIT)
        self.lower = torch.cat([joint_range[:, 0].float(), -offset_limit]).to(self.device)
        self.upper = torch.cat([joint_range[:, 1].float(), offset_limit]).to(self.device)
        self.knot_times = spline.knot_times(config.horizon, config.num_knots, device=self.device)
        self.knot_times_host = self.knot_times.cpu()
        step_times = torch.arange(self.horizon_steps, dtype=torch.float64, device=self.device) * backend.timestep
        self.W = spline.interpolation_matrix(self.knot_times, step_times, config.interpolation).float()
        H = config.num_knots
        # per-plan inputs, one device buffer filled by one copy: [mean knots | prior knots | command | drift | the
        # task's command | recently pushed (| the rollouts' prior context)], each [E, .]
        self._sizes = (E * H * D, E * H * D, E * 3, E * 2, E * 3, E)
        self.rollout_prior = rollout_prior
        if config.prior_in_loop != (rollout_prior is not None):
            raise ValueError("MPPIConfig.prior_in_loop needs a RolloutPrior (and a RolloutPrior needs prior_in_loop)")
        if rollout_prior is not None:
            if not backend.supports_chunks:
                raise ValueError(f"the prior-in-the-loop mode needs a backend that rolls out in chunks; the "
                                 f"{backend.name!r} backend does not")
            self._chunk_steps = chunk_steps(backend.timestep)
            self.policy_steps = policy_steps(config.horizon)
            self._sizes += (rollout_prior.context_size(self.policy_steps),)
        self._inputs = torch.zeros(sum(self._sizes), device=self.device)
        self._staging = torch.zeros(self._inputs.shape, pin_memory=self.device.type == "cuda")
        gains = gains or Gains(np.zeros(J), np.zeros(J), np.full(J, np.inf))
        on_device = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float32, device=self.device)
        self._start = torch.zeros(E, backend.model.nq, device=self.device)
        self._gains = tuple(on_device(g) for g in (gains.kp, gains.kd, gains.effort_limit))
        self._shape = (H, D)
        self.stats = PlannerStats()
        self._graph = None
        self._capture_wanted = capture_plan
        self._host_buffer = self._copied = None
        self.graph_mode = backend.graph_mode  # "plan" once the whole iteration is captured

    def noise_factors(self, task_command: torch.Tensor, pushed: torch.Tensor | None = None) -> torch.Tensor | None:
        """[E, D] the factor on each episode's sampled noise: walk_leg_sigma / the legs' sigma on the legs where
        the task's command [E, 3] is a walk (not the gait clock's standing_mask) and the robot is not ``pushed``
        [E] bool, else 1; with walk_leg_full_speed at least the commanded speed / it (at most 1). None where the
        rule is off. Branch-free on the device."""
        if self._walk_noise is None:
            return None
        walking = ~standing_mask(task_command)
        if pushed is not None:
            walking = walking & ~pushed
        walk_noise = self._walk_noise.expand(len(task_command), -1)
        full_speed = self.config.walk_leg_full_speed
        if full_speed is not None:  # [E, 1]: the share of the legs' sigma the commanded speed asks for
            share = (planar_speed(task_command) / full_speed).clamp(max=1.0)[:, None]
            walk_noise = torch.maximum(walk_noise, share)
        return torch.where(walking[:, None], walk_noise, torch.ones_like(walk_noise))

    def carried_mean(self, prior_knots: torch.Tensor, correction: torch.Tensor,
                     task_command) -> torch.Tensor:
        """The mean of a plan for a new prior target: its knots [..., H, D] plus MPPIConfig.carry of the last plan's
        correction (its refined knots shifted to this plan's knot times, minus the prior target they refined);
        carry_when 'standing': only where the task's command [..., 3] (before the guidance; a tensor or an array)
        is zero, elsewhere the prior's knots."""
        carried = prior_knots + self._carry_share[prior_knots.device.type] * correction
        if self.config.carry_when == "always":
            return carried
        standing = (torch.as_tensor(task_command, device=prior_knots.device) == 0).all(dim=-1)
        return torch.where(standing[..., None, None], carried, prior_knots)

    def reset(self, start_qpos) -> None:
        """A new episode (or batch of them): its start state (CostContext.start_qpos; [nq], or [E, nq]) and
        fresh statistics."""
        start = torch.as_tensor(np.asarray(start_qpos), dtype=torch.float32)
        start = start[None] if start.ndim == 1 else start
        if start.shape != self._start.shape:  # the buffer may be captured in a CUDA graph: never reallocate it
            raise ValueError(f"start qpos has shape {tuple(start.shape)}, the planner's (episodes, model) "
                             f"{tuple(self._start.shape)}")
        self._start.copy_(start)
        if hasattr(self.sampler, "reset"):
            self.sampler.reset()
        self.stats = PlannerStats()

    def clip(self, knots: torch.Tensor) -> torch.Tensor:
        """Knots inside the joint range: what a rollout or the robot executes."""
        return torch.clamp(knots, self.lower, self.upper)

    def plan(self, state: SimState, mean_knots: torch.Tensor, prior_knots: torch.Tensor | None = None,
             command=(0.0, 0.0, 0.0), prior_step: int = 0, prior_context: PriorContext | None = None,
             drift=(0.0, 0.0), task_command=None, pushed: bool = False) -> Plan:
        """Refine ``mean_knots`` [H, D] from ``state`` (D: the joints; prior in the loop, 3 command offsets
        after them); ``prior_knots`` (default: the mean) are the prior's
        un-refined knots, ``command`` the prior's (vx, vy, wz), ``drift`` the pelvis' recent average world-frame
        (vx, vy) (all three for the cost context); ``task_command`` the task's before the guidance (default:
        ``command``; whether the robot walks) and ``pushed`` (whether it recovers from a push: RecoveryGate.pushed)
        set the legs' noise (MPPIConfig.walk_leg_sigma); ``prior_context``:
        the world's prior at ``state`` (prior-in-the-loop mode only; the plan must start at a policy step).

        Branch-free on the device: a diverged rollout gets infinite cost and zero weight; if all diverge,
        the update is skipped (the mean knots are returned) and counted. One host sync, at the end."""
        if self.num_episodes != 1:
            raise ValueError(f"plan() is for one episode; this planner plans {self.num_episodes}: use plan_batch")
        mean_knots = mean_knots.detach().to("cpu", torch.float32)
        prior_knots = mean_knots if prior_knots is None else prior_knots.detach().to("cpu", torch.float32)
        if mean_knots.shape != self._shape or prior_knots.shape != self._shape:
            raise ValueError(f"knots have shapes {tuple(mean_knots.shape)}, {tuple(prior_knots.shape)}; "
                             f"the planner expects {self._shape} (knots x channels: joints, prior in the loop "
                             f"also 3 command offsets)")
        drift = torch.as_tensor(drift, dtype=torch.float32)
        if drift.shape != (2,):  # the input buffer's slot: a wrong size would fail in the copy, far from here
            raise ValueError(f"drift must be the pelvis' world-frame (vx, vy), shape (2,); got {tuple(drift.shape)}")
        command = torch.as_tensor(command, dtype=torch.float32)
        task_command = command if task_command is None else torch.as_tensor(task_command, dtype=torch.float32)
        if command.shape != (3,) or task_command.shape != (3,):
            raise ValueError(f"command and task_command must be (vx, vy, wz), got shapes {tuple(command.shape)}, "
                             f"{tuple(task_command.shape)}")
        inputs = [mean_knots.reshape(-1), prior_knots.reshape(-1), command, drift, task_command,
                  torch.tensor([float(pushed)])]
        if self.rollout_prior is not None:
            if prior_context is None:
                raise ValueError("the prior-in-the-loop planner needs the world's prior context for each plan")
            context = torch.as_tensor(prior_context.flat(), dtype=torch.float32)
            if context.numel() != self._sizes[-1]:
                raise ValueError(f"prior context has {context.numel()} values, the planner expects "
                                 f"{self._sizes[-1]} ({self.policy_steps} policy steps)")
            inputs.append(context)
        torch.cat(inputs, out=self._staging)
        self._inputs.copy_(self._staging, non_blocking=True)
        self.backend.load_state(state)
        mean, costs, stats = self._run()
        # one device->host copy of everything the plan hands on (the knots, the costs, the stats): the world's
        # PD loop evaluates the plan on the host, and the next plan's warm start is built there
        H, D = self._shape
        packed = self._to_host(torch.cat([mean.reshape(-1), costs.reshape(-1), stats.reshape(-1)]))
        mean, costs = packed[: H * D].view(H, D), packed[H * D : -5]
        ess, diverged, overflowed, ok, scale = packed[-5:].tolist()
        all_diverged = ok == 0.0
        self.stats.plans += 1
        self.stats.diverged_rollouts += int(diverged)
        self.stats.overflowed_rollouts += int(overflowed)
        self.stats.all_diverged_events += int(all_diverged)
        self.stats.ess.append(ess)
        self.stats.sigma_scale.append(scale)
        return Plan(state.time, mean, self.knot_times_host, self.config.interpolation,
                    prior_knots[0, : self.num_joints].numpy(), prior_step, costs, ess, int(diverged), all_diverged)

    def plan_batch(self, states: StartStates, mean_knots: torch.Tensor, prior_knots: torch.Tensor,
                   command: torch.Tensor, drift: torch.Tensor | None = None, task_command: torch.Tensor | None = None,
                   pushed: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """One plan for each of the E episodes, from their states: mean and prior knots [E, H, J], commands
        [E, 3], drifts [E, 2], the tasks' commands [E, 3] and pushed [E] (``plan``'s; None: zero, the commands,
        none pushed) (device tensors) -> (refined knots [E, H, J], costs
        [E, N], stats [E, 5]: ESS, diverged, overflowed, any finite, noise scale), device tensors the next plan
        overwrites. No host sync."""
        E, (H, D) = self.num_episodes, self._shape
        if tuple(mean_knots.shape) != (E, H, D) or tuple(prior_knots.shape) != (E, H, D) \
                or tuple(command.shape) != (E, 3) or (drift is not None and tuple(drift.shape) != (E, 2)) \
                or (task_command is not None and tuple(task_command.shape) != (E, 3)) \
                or (pushed is not None and tuple(pushed.shape) != (E,)):
            raise ValueError(f"plan_batch got knots {tuple(mean_knots.shape)}, {tuple(prior_knots.shape)}, "
                             f"commands {tuple(command.shape)} and drifts "
                             f"{None if drift is None else tuple(drift.shape)}, task commands "
                             f"{None if task_command is None else tuple(task_command.shape)}, pushed "
                             f"{None if pushed is None else tuple(pushed.shape)}; expected ({E}, {H}, {D}), ({E}, 3), "
                             f"({E}, 2), ({E}, 3) and ({E},)")
        drift = command.new_zeros(E, 2) if drift is None else drift
        task_command = command if task_command is None else task_command
        pushed = command.new_zeros(E) if pushed is None else pushed.to(command.dtype)
        torch.cat([mean_knots.reshape(-1), prior_knots.reshape(-1), command.reshape(-1), drift.reshape(-1),
                   task_command.reshape(-1), pushed], out=self._inputs)
        self.backend.load_states(states)
        return self._run()

    def _run(self):
        """The plan's iterations from the loaded inputs: captured on the first plan (where the backend can),
        replayed after."""
        if self._capture_wanted:
            self._capture_wanted = False
            generators = {id(g): g for g in (*self.generators, *getattr(self.sampler, "generators", ()),
                                             getattr(self.sampler, "generator", None)) if g is not None}
            self._graph = self.backend.capture_plan(lambda run: self._iterate(run), list(generators.values()),
                                                    getattr(self.sampler, "reset", None))
            self.graph_mode = "plan" if self._graph is not None else self.backend.graph_mode
        return self._graph() if self._graph is not None else self._iterate(self.backend.run_loaded)

    def _to_host(self, packed: torch.Tensor) -> torch.Tensor:
        """Device->host copy that waits without spinning a CPU core on a GPU (a blocking-sync event): the
        planner shares the CPU with the real-time world thread (and, in a container, a CPU quota)."""
        if self.device.type != "cuda":
            return packed.cpu()
        if self._host_buffer is None or self._host_buffer.shape != packed.shape:
            self._host_buffer = torch.empty(packed.shape, dtype=packed.dtype, pin_memory=True)
            self._copied = torch.cuda.Event(blocking=True)
        self._host_buffer.copy_(packed, non_blocking=True)
        self._copied.record()
        self._copied.synchronize()
        return self._host_buffer.clone()  # the plan keeps its own copy; the buffer serves the next plan

    def _context(self, prior_knots: torch.Tensor, command: torch.Tensor, drift: torch.Tensor,
                 pushed: torch.Tensor) -> CostContext:
        kp, kd, limit = self._gains
        prior_targets = spline.interpolate(prior_knots, self.W)[..., : self.num_joints]
        N = self.config.num_samples
        return CostContext(per_rollout(self._start, N), per_rollout(command, N), per_rollout(prior_targets, N),
                           kp, kd, limit, per_rollout(drift, N), per_rollout(pushed, N))

    def _iterate(self, run: Callable[[torch.Tensor], Rollout]):
        """All MPPI iterations of one plan, on the device, from the input buffer: (refined knots [E, H, D], last
        costs [E, N], stats [E, 5]: ESS, diverged, overflowed, any finite, the sampler's noise scale).
        ``run(targets [E * N, T, J])`` rolls out from the loaded states."""
        E, N = self.num_episodes, self.config.num_samples
        mean_flat, prior_flat, command, drift, task_command, pushed, *context = torch.split(self._inputs,
                                                                                               self._sizes)
        base, prior = mean_flat.view(E, *self._shape), prior_flat.view(E, *self._shape)
        ctx = self._context(prior, command.view(E, 3), drift.view(E, 2), pushed.view(E, 1))
        mean = base
        diverged = torch.zeros(E, device=self.device)
        overflowed = torch.zeros(E, device=self.device)
        any_finite = torch.ones(E, dtype=torch.bool, device=self.device)
        noise = self.noise_factors(task_command.view(E, 3), pushed > 0)
        for _ in range(self.config.iterations):
            eps = per_episode(self.sampler, mean)  # [E, N, H, D]
            if noise is not None:
                eps = eps * noise[:, None, None, :]
            targets = spline.interpolate(self.clip(mean[:, None] + eps), self.W).flatten(0, 1)  # [E * N, T, D]
            if self.rollout_prior is None:
                rollout = run(targets)
            else:  # residuals on the prior's own targets (which the rollouts compute as they go) and its command
                J = self.num_joints
                rollout = closed_loop_rollout(self.backend, targets[..., :J] - ctx.prior_targets, targets[..., J:],
                                              prior[0, 0, :J], self.rollout_prior, context[0], self.policy_steps,
                                              self._chunk_steps)
            costs = self.cost(rollout, ctx).view(E, N)
            bad = rollout.diverged().view(E, N) | ~torch.isfinite(costs)
            costs = torch.where(bad, torch.full_like(costs, torch.inf), costs)
            diverged = diverged + bad.sum(1)
            if rollout.overflow is not None:
                overflowed = overflowed + rollout.overflow.view(E, N).sum(1)
            weights = per_episode(self.update.weights, costs)
            any_finite = any_finite & (~bad).any(1)
            step = per_episode(self.update.step, weights, eps)
            mean = torch.where(any_finite[:, None, None], self.clip(mean + step), base)
        ess = 1.0 / (weights**2).sum(1).clamp_min(1e-30) * any_finite
        scale = torch.ones(E, device=self.device)
        if hasattr(self.sampler, "adapt"):  # an adaptive sampler's noise scale for the next plan
            self.sampler.adapt(ess if getattr(self.sampler, "batched", False) else ess[0])
            scale = self.sampler.scale.expand(E)
        return mean, costs, torch.stack([ess, diverged, overflowed, any_finite.float(), scale], dim=1)
