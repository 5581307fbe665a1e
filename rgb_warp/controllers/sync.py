"""Synchronous RGB: the world waits while the planner plans (deterministic)."""
from __future__ import annotations

import math

import mujoco
import numpy as np

from rgb_warp.backends.base import SimState
from rgb_warp.controllers.rgb import AppliedPlan, RGBController, in_effect
from rgb_warp.controllers.rl import RLController
from rgb_warp.mppi import KnotMPPI
from rgb_warp.prediction import StatePredictor, delay_steps
from rgb_warp.tasks import PAPER_UPDATE_RATE_HZ

REPLAN_RATE = PAPER_UPDATE_RATE_HZ  # [Hz] of simulated time: sync plans as often as the paper's planner updated


def check_plan_delay(delay: float) -> None:
    """A simulated plan delay [s] is a finite number >= 0 (LoopConfig's and SyncRGB's rule)."""
    if not (math.isfinite(delay) and delay >= 0):
        raise ValueError(f"plan_delay must be a finite number >= 0 [s], got {delay}")


class ReplanSchedule:
    """When a synchronous plan is due: at the episode's first step, then every 1/rate s of simulated time (a
    plan that comes late does not shift the grid). SyncRGB's rule; the batched runner decides it the same way."""

    def __init__(self, rate: float = REPLAN_RATE):
        if not rate > 0:
            raise ValueError(f"replan_rate must be > 0 Hz, got {rate}")
        self.period = 1.0 / rate
        self.next = 0.0  # reset() sets the episode's start

    def reset(self, t: float) -> None:
        """The episode starts at t: a plan is due now."""
        self.next = t

    def due(self, t: float) -> bool:
        return t + 1e-9 >= self.next

    def planned(self, t: float) -> None:
        """A plan was made at t: the next is due at the first grid time after it."""
        while self.next <= t + 1e-9:
            self.next += self.period


class SyncRGB(RGBController):
    """Plans every 1/replan_rate s of simulated time from the world's current state (prior in the loop: at the
    first of the prior's steps due).

    plan_delay [s]: a plan takes effect that long after the state it starts from (as in async mode, where plans
    start from a state some ms old); meanwhile the world executes the previous plan. ``planners`` plans are on
    their way at most (async mode's planner threads): the next starts once one of them took effect. Each plan
    warm-starts from the newest one that took effect, as an async planner's from the newest handed over.
    ``predictor`` (rgb_warp.prediction): each delayed plan starts from the state predicted for when it takes effect.
    ``foresight`` (rgb_warp.foresight.EpisodeForesight): forecasts decide the executed target after a push.
    """

    def __init__(self, prior: RLController, planner: KnotMPPI, active: bool, replan_rate: float = REPLAN_RATE,
                 warm_start: bool = True, recovery=None, plan_delay: float = 0.0,
                 predictor: StatePredictor | None = None, planners: int = 1, foresight=None):
        check_plan_delay(plan_delay)
        if not (isinstance(planners, int) and planners >= 1) or (planners > 1 and plan_delay == 0):
            raise ValueError(f"planners (plans on their way at once) must be 1, or >= 1 with a plan_delay > 0; got "
                             f"{planners!r} with plan_delay {plan_delay}")
        self.schedule = ReplanSchedule(replan_rate)
        self.plan_delay = plan_delay
        self.predictor = predictor
        self.planners_in_flight = planners
        self._pending: list[tuple[float, AppliedPlan]] = []  # (when it takes effect, the plan), oldest first
        super().__init__(prior, [planner], active, warm_start, recovery, foresight)
        self.check_prediction(predictor is not None)
        if plan_delay >= self.horizon:
            raise ValueError(f"plan_delay {plan_delay} s is not shorter than the planner's horizon {self.horizon} s: "
                             f"every plan would take effect too old to apply")

    def reset(self, data: mujoco.MjData) -> None:
        super().reset(data)
        self.schedule.reset(float(data.time))
        self._pending = []

    def act(self, data: mujoco.MjData) -> np.ndarray:
        recovering = self.recovering(data)
        self.set_command_offset(None if recovering else self._latest, data.time)
        q_rl = self.prior.act(data)
        if not self.active:
            return q_rl
        while self._pending and data.time + 1e-9 >= self._pending[0][0]:
            self._latest = self._pending.pop(0)[1]
            self._warm = self._latest.plan
        # while all planners' plans are on their way (plan_delay) the next waits
        first = self._latest is None and not self._pending
        due = len(self._pending) < self.planners_in_flight and (first or self.schedule.due(data.time))
        if self.prior_in_loop and not self.prior.stepped:
            due = False  # prior in the loop: plans start at the prior's steps (at most replan_rate per s)
        if due:
            state, prior = SimState.from_data(data), self.prior
            steps = delay_steps(self.plan_delay, self.physics_dt)
            if self.predictor is not None and steps > 0:
                prior, plans = self.prior.forecaster(), [*(p for _, p in reversed(self._pending)), self._latest]
                state = self.predicted_state(self.predictor, state, steps, recovering, lambda t: in_effect(plans, t),
                                             q_rl, prior)
            plan = self.make_plan(self.planner, state, prior.q_des, prior.generation, prior.current_command,
                                  prior.task_command, self.snapshot_context(data.time), self.drift(),
                                  self.pushed(data.time), source_time=float(data.time))
            if self.plan_delay > 0:  # a predicted plan's state is at the step it takes effect
                self._pending.append((state.time if self.predictor is not None else data.time + self.plan_delay,
                                      plan))
            else:
                self._latest, self._warm = plan, plan.plan
            self.schedule.planned(data.time)
        return self.foreseen(data, recovering, self.executed(recovering, self._latest, data.time, q_rl), q_rl)
