"""What the synchronous and the asynchronous RGB controllers share: the prior, the planners, warm starts, how a
plan is applied, and the episode's planner statistics."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np
import torch

from rgb_warp.backends.base import SimState
from rgb_warp.controllers.rl import RLController
from rgb_warp.foresight import EpisodeForesight, decide
from rgb_warp.mppi import KnotMPPI, Plan, PlannerStats
from rgb_warp.prediction import StatePredictor
from rgb_warp.prior import POLICY_DT
from rgb_warp.recovery import RecoveryConfig, RecoveryGate, blended
from rgb_warp.rollout_prior import COMMAND_CHANNELS


@dataclass
class RGBStats:
    """One episode's planner figures (wall and simulated seconds)."""

    plan_times: list[float] = field(default_factory=list)  # simulated start time of each plan
    plan_latencies: list[float] = field(default_factory=list)  # wall seconds per plan (with its warm start)
    staleness: list[float] = field(default_factory=list)  # simulated age of the applied plan at each step
    stale_steps: int = 0  # steps on the prior alone because the latest plan was older than its horizon
    recovery_steps: int = 0  # steps on the prior alone while the robot recovered from a disturbance
    shielded_steps: int = 0  # steps on the prior alone because the plan's forecast fell (rgb_warp.foresight)
    # asynchronous mode only
    plan_done_wall: list[float] = field(default_factory=list)  # wall clock at each applied plan's completion
    planner_cycles: list[tuple[float, float, float]] = field(default_factory=list)  # (wait, plan, cycle) wall s
    superseded_plans: int = 0  # finished after a plan from a newer state: dropped
    plan_delays: list[float] = field(default_factory=list)  # simulated s from each plan's state to the world's step
    predicted_delays: list[float] = field(default_factory=list)  # s each plan's start state was predicted ahead


def table_steps(horizon: float, physics_dt: float) -> int:
    """World steps a plan's target table covers: its start and every step within its horizon."""
    return int(np.floor(horizon / physics_dt + 1e-9)) + 1


@dataclass(frozen=True)
class AppliedPlan:
    plan: Plan
    table: np.ndarray  # [steps, D] the refined knot channels at the plan's start + k physics steps
    source_time: float  # the world state's time it was planned from (plan.t0 is later where that was predicted)


def in_effect(plans, t: float) -> AppliedPlan | None:
    """The newest of ``plans`` (newest first; None skipped) that has started by t: what the world executes then."""
    return next((p for p in plans if p is not None and p.plan.t0 <= t + 1e-9), None)


class RGBController:
    """RGB: the prior's target (50 Hz) is the mean of knot-MPPI, refined from the world's state.

    One application rule for both loops: the world executes the latest plan's refined target at the current
    time, shifted by how far the prior's target moved since the plan was made (so a plan that finished after
    the prior stepped on corrects the new target instead of replaying the old one); a plan older than its
    horizon is feedback on a past state and is not applied (the prior acts alone). With no active cost term
    the controller is exactly RLController.

    warm_start: between prior updates the next plan starts from the previous refined knots, time-shifted
    (Algorithm 1 of the paper keeps z-bar across planner iterations until the prior overwrites it).
    """

    def __init__(self, prior: RLController, planners: list[KnotMPPI], active: bool, warm_start: bool = True,
                 recovery: RecoveryConfig | None = None, foresight: EpisodeForesight | None = None):
        if not planners:
            raise ValueError("an RGB controller needs at least one planner")
        if len({p.device for p in planners}) != 1:
            raise ValueError(f"all planners of one controller must share a device, got {[p.device for p in planners]}")
        self.prior = prior
        self.planners = list(planners)
        self.active = active
        self.warm_start = warm_start
        planners[0].config.check_warm_start(warm_start)
        self.physics_dt = prior.physics_dt
        self.horizon = planners[0].config.horizon
        if planners[0].rollout_prior is not None and abs(prior.decimation * prior.physics_dt - POLICY_DT) > 1e-9:
            raise ValueError(f"the prior-in-the-loop mode needs a world timestep that divides the policy period "
                             f"{POLICY_DT} s; got {prior.physics_dt} s")
        self._table_steps = table_steps(self.horizon, self.physics_dt)
        self.gate = RecoveryGate(recovery or RecoveryConfig(), self.physics_dt)
        self.foresight = foresight
        self._shielded_until = -math.inf
        guidance = prior.guidance
        # the guidance's pushed speed reads the gate; with the gate off no push is ever known (the prior's flag stays
        # False), so there is nothing to ask it
        self._guided_when_pushed = (guidance is not None and guidance.config.pushed_max_speed is not None
                                    and self.gate.config.speed > 0)
        self.stats = RGBStats()
        self._latest: AppliedPlan | None = None
        self._warm: Plan | None = None  # the plan the next warm start shifts

    def check_prediction(self, predicting: bool) -> None:
        """Delay compensation (rgb_warp.prediction) needs plans that may start at any step."""
        if predicting and self.prior_in_loop:
            raise ValueError("delay compensation is not built for the prior-in-the-loop mode (its plans start at "
                             "the prior's steps): use --no-delay-compensation")

    @property
    def planner(self) -> KnotMPPI:
        return self.planners[0]

    def reset(self, data: mujoco.MjData) -> None:
        self.prior.reset(data)
        for planner in self.planners:
            planner.reset(data.qpos)
        self.stats = RGBStats()
        self._latest = self._warm = None
        self.gate.reset()
        self._shielded_until = -math.inf

    def recovering(self, data: mujoco.MjData) -> bool:
        """Whether the robot recovers from a push this step (rgb_warp.recovery: the prior, plus the gate's share of
        the plan's correction); call once per world step."""
        if not self.active:
            return False
        yielding = bool(self.gate.update(float(data.time), torch.from_numpy(data.qvel[None]),
                                         torch.from_numpy(data.qpos[None]))[0])
        self.stats.recovery_steps += yielding
        if self._guided_when_pushed:  # before the prior's step: its guided command (no gate query per step otherwise)
            self.prior.pushed = self.pushed(float(data.time))
        return yielding

    def drift(self) -> np.ndarray:
        """The pelvis' world-frame (vx, vy) averaged over ~0.5 s (the gate's running average; zero before the
        first step): the plans' CostContext.drift."""
        average = self.gate.average
        return np.zeros(2) if average is None else average[0].numpy().copy()

    def pushed(self, t: float) -> bool:
        """Whether the robot recovers from a push (the gate's RecoveryGate.pushed): the plans' legs keep sigma."""
        pushed = self.gate.pushed(t)
        return pushed is not None and bool(pushed[0])

    def planner_stats(self) -> PlannerStats:
        """The planners' statistics of this episode, merged."""
        merged = PlannerStats()
        for planner in self.planners:
            merged = merged.merged(planner.stats)
        return merged

    def warm_start_source(self) -> Plan | None:
        return self._warm

    @property
    def prior_in_loop(self) -> bool:
        """The planners roll the prior out closed loop: they plan from the world's state at the prior's steps."""
        return self.planner.rollout_prior is not None

    def mean_knots(self, t: float, prior_knots: torch.Tensor, generation: int,
                   task_command: np.ndarray) -> torch.Tensor:
        """The next plan's mean: the previous plan shifted to start at t if it refined the same prior target
        (a warm start), else the prior's knots plus MPPIConfig.carry of the previous plan's correction (none by
        default). Prior in the loop every plan has a new prior target, so the residual starts at zero each time
        (measured: residuals carried over random-walk, and the G1 falls)."""
        previous = self.warm_start_source()
        if previous is None or not self.warm_start:
            return prior_knots
        same_target = previous.prior_step == generation
        if not (same_target or self.planner.config.carry > 0):
            return prior_knots
        shifted = previous.shifted_knots(t)
        if same_target:
            return shifted
        correction = shifted - torch.as_tensor(previous.prior_target, dtype=shifted.dtype)
        return self.planner.carried_mean(prior_knots, correction, task_command)

    def nominal_knots(self, prior_target: np.ndarray) -> torch.Tensor:
        """[H, D] the prior's target held over the horizon (prior in the loop: and no command offset)."""
        row = torch.as_tensor(prior_target, dtype=torch.float32)
        if self.prior_in_loop:
            row = torch.cat([row, torch.zeros(COMMAND_CHANNELS)])
        return row.expand(self.planner.config.num_knots, -1)

    def snapshot_context(self, t: float):
        """The prior's context for a plan from the world's state now (prior in the loop), else None."""
        return self.prior.rollout_context(t, self.planner.policy_steps) if self.prior_in_loop else None

    def make_plan(self, planner: KnotMPPI, state: SimState, prior_target: np.ndarray, generation: int,
                  command: np.ndarray, task_command: np.ndarray, context=None, drift=(0.0, 0.0),
                  pushed: bool = False, source_time: float | None = None) -> AppliedPlan:
        """A plan refining the prior's target; ``command`` the prior's (guided) command the costs see,
        ``task_command`` the task's before the guidance (carry_when 'standing', walk_leg_sigma); ``pushed``: the
        robot recovers from a push (RGBController.pushed); ``source_time``: the world state's
        time where ``state`` is predicted from it (default: its own)."""
        prior_knots = self.nominal_knots(prior_target)
        start = time.perf_counter()
        mean = self.mean_knots(state.time, prior_knots, generation, task_command)
        plan = planner.plan(state, mean, prior_knots, command, prior_step=generation, prior_context=context,
                            drift=drift, task_command=task_command, pushed=pushed)
        self.stats.plan_latencies.append(time.perf_counter() - start)
        self.stats.plan_times.append(state.time)
        return AppliedPlan(plan, plan.targets(plan.t0, self.physics_dt, self._table_steps),
                           state.time if source_time is None else source_time)

    def apply(self, applied: AppliedPlan | None, t: float, q_rl: np.ndarray, record: bool = True) -> np.ndarray:
        """``record``: count the step in the staleness statistics (not for a prediction's steps)."""
        if applied is None:
            return q_rl
        age = t - applied.plan.t0
        step = int(round(age / self.physics_dt))
        if step < 0:  # a plan is applied from its start on (a predicted start waits: see predicted_state)
            raise RuntimeError(f"plan from t0 = {applied.plan.t0:.4f} s applied at {t:.4f} s, before it starts")
        if record:
            self.stats.staleness.append(age)
        if step >= len(applied.table):
            self.stats.stale_steps += record
            return q_rl
        J = len(q_rl)
        return applied.table[step, :J] + (q_rl - applied.plan.prior_target)

    def executed(self, recovering: bool, applied: AppliedPlan | None, t: float, q_rl: np.ndarray,
                 record: bool = True) -> np.ndarray:
        """The target the world executes: the plan's, or while recovering the prior's plus the gate's blend of the
        plan's correction (rgb_warp.recovery.blended)."""
        blend = float(self.gate.share[0]) if recovering else 1.0
        if blend == 0:  # the prior alone: no plan lookup (nor its staleness statistics)
            return q_rl
        return blended(blend, recovering, q_rl, self.apply(applied, t, q_rl, record), self.gate.config.clip)

    def foreseen(self, data: mujoco.MjData, recovering: bool, target: np.ndarray, q_rl: np.ndarray) -> np.ndarray:
        """The target the world executes with foresight (rgb_warp.foresight; none: ``target``, the executed one):
        at the prior's steps while recovering from a push, forecasts decide this policy period."""
        if self.foresight is None or not self.active:
            return target
        t = float(data.time)
        if self._shielded_until == math.inf and not recovering:  # a 'window' shield ends with the gate's window
            self._shielded_until = -math.inf
        if self.prior.stepped and self.pushed(t) and self.gate.config.forecasts_at(t) \
                and self._shielded_until != math.inf:
            plan_falls = self.foresight.falls(data, self.prior, target, lambda t_, q: self.executed(
                recovering, self._latest, t_, q, record=False))
            prior_falls = (plan_falls or recovering) and self.foresight.falls(data, self.prior, q_rl)
            shielded, whole = decide(*(torch.tensor([x]) for x in (plan_falls, prior_falls, recovering)))
            self.gate.keep_whole_correction(whole)
            self._shielded_until = self.gate.config.shield_end(t, recovering) if bool(shielded[0]) else -math.inf
        if t < self._shielded_until:
            self.stats.shielded_steps += 1
            return q_rl
        return target

    def predicted_state(self, predictor: StatePredictor, state: SimState, steps: int, recovering: bool,
                        applied_at, q_rl: np.ndarray, prior: RLController) -> SimState:
        """Delay compensation (rgb_warp.prediction): the world's state ``steps`` world steps after ``state`` (whose
        step's target ``q_rl`` the prior gave), the world executing meanwhile what it will: the plan
        ``applied_at(t)`` on the targets of ``prior``, a forecaster (RLController.forecaster) of the world's prior
        that acts on the predicted states, the gate as it is now. ``prior`` is left at the predicted step: its
        target there is the one a plan from the predicted state refines."""
        def target(k: int, data: mujoco.MjData) -> np.ndarray:
            return self.executed(recovering, applied_at(data.time), data.time, q_rl if k == 0 else prior.act(data),
                                 record=False)

        predicted = predictor.predict(state, steps, target)
        prior.act(predictor.data)  # the prior's step at the predicted state
        return predicted

    def set_command_offset(self, applied: AppliedPlan | None, t: float) -> None:
        """Prior in the loop: the world's prior gets the plan's command offset at t (none from a stale plan)."""
        if not self.prior_in_loop:
            return
        step = None if applied is None else int(round((t - applied.plan.t0) / self.physics_dt))
        if step is None or step >= len(applied.table):
            self.prior.command_offset = np.zeros(COMMAND_CHANNELS)
            return
        self.prior.command_offset = applied.table[step, len(applied.plan.prior_target):]

    def close(self) -> None:
        """Release the planners' backends (thread pools, device buffers)."""
        for planner in self.planners:
            planner.backend.close()
