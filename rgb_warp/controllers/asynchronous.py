"""Asynchronous RGB, as in the paper's implementation: planners in their own threads beside a real-time world."""
from __future__ import annotations

import threading
import time
from contextlib import ExitStack, nullcontext

import mujoco
import numpy as np
import torch

from rgb_warp.backends.base import SimState
from rgb_warp.controllers.realtime import real_time_process
from rgb_warp.controllers.rgb import AppliedPlan, RGBController, in_effect
from rgb_warp.controllers.rl import RLController
from rgb_warp.mppi import KnotMPPI
from rgb_warp.prediction import DelayEstimate, StatePredictor, delay_steps


class AsyncRGB(RGBController):
    """Each planner thread plans from the newest world state it has not planned from; each finished plan is
    applied at once (see RGBController for how). Use with a real-time loop.

    Several planners (own backend, own CUDA stream) stagger and deliver up to K x the update rate of one while
    each plan keeps one planner's latency (on a GPU at small N most of a plan is launch latency, not work).
    A plan that finishes after one from a newer state is dropped.

    ``predictors`` (rgb_warp.prediction, one per planner): each plan starts from the world's state predicted over
    the delay the recent plans had (from their state to the world), and takes effect at the predicted time.
    """

    def __init__(self, prior, planners: list[KnotMPPI], active: bool, warm_start: bool = True, recovery=None,
                 predictors: list[StatePredictor] | None = None):
        super().__init__(prior, planners, active, warm_start, recovery)
        if predictors is not None and len(predictors) != len(planners):
            raise ValueError(f"{len(predictors)} state predictors for {len(planners)} planners: one each")
        self.check_prediction(predictors is not None)
        self.predictors = predictors

    def reset(self, data: mujoco.MjData) -> None:
        self.end_episode()
        super().reset(data)
        self._cond = threading.Condition()
        self._stop = threading.Event()
        # (sequence, recovering, the prior's forecaster (delay compensation) or None, state, prior target, its
        # generation, command, task command, context, drift)
        self._snapshot: tuple | None = None
        self._pending: AppliedPlan | None = None  # handed over, takes effect at its t0 (a predicted start)
        self._world_time = float(data.time)  # the world's step now (for the plans' delays)
        self.delay = DelayEstimate()
        self._taken = 0  # sequence number of the newest snapshot a planner took
        self._error: BaseException | None = None
        self._threads: list[threading.Thread] = []
        if not self.active:
            return
        self._prime(SimState.from_data(data))
        self._process_settings = ExitStack()  # undone in end_episode()
        self._process_settings.enter_context(real_time_process())
        for k, planner in enumerate(self.planners):
            predictor = None if self.predictors is None else self.predictors[k]
            thread = threading.Thread(target=self._work, args=(planner, predictor, self._cond, self._stop),
                                      name=f"rgb-planner-{k}", daemon=True)
            thread.start()
            self._threads.append(thread)

    @property
    def running_threads(self) -> int:
        return len(self._threads)

    def _prime(self, state: SimState) -> None:
        """One discarded plan per planner before the world starts: CUDA-graph capture (and compilation) must
        not eat into the real-time episode, and two threads must not capture at once."""
        knots = self.nominal_knots(self.prior.q_des)
        context = self.snapshot_context(state.time)
        for planner in self.planners:
            planner.plan(state, knots, knots, self.prior.current_command, prior_context=context)
            planner.reset(state.qpos)  # statistics and adaptive-noise state start with the episode

    def warm_start_source(self):
        with self._cond:  # the planner threads hand plans over under this lock
            return self._warm

    def _next_snapshot(self, cond: threading.Condition, stop: threading.Event) -> tuple | None:
        with cond:
            while not stop.is_set():
                if self._snapshot is not None and self._snapshot[0] > self._taken:
                    self._taken = self._snapshot[0]
                    return self._snapshot[1:]
                cond.wait(timeout=0.1)
        return None

    def _work(self, planner: KnotMPPI, predictor: StatePredictor | None, cond: threading.Condition,
              stop: threading.Event) -> None:
        """One planner thread of one episode (its own cond/stop: a late thread never touches the next episode)."""
        # own stream: the planners' graphs run concurrently on the GPU (torch's current stream is per thread)
        stream = torch.cuda.stream(torch.cuda.Stream(planner.device)) if planner.device.type == "cuda" else None
        try:
            with stream or nullcontext():
                while True:
                    cycle_start = time.perf_counter()
                    if (snapshot := self._next_snapshot(cond, stop)) is None:
                        break
                    plan_start = time.perf_counter()
                    recovering, prior, state, *plan_args = snapshot
                    start = state
                    if predictor is not None:
                        start, plan_args[:4] = self._predicted_start(predictor, state, plan_args[0], recovering, prior)
                    applied = self.make_plan(planner, start, *plan_args, source_time=state.time)
                    plan_end = time.perf_counter()
                    self._hand_over(applied, cycle_start, plan_start, plan_end)
        except BaseException as exc:  # surfaced in act(): a dead planner must not go unnoticed
            self._error = exc

    def _predicted_start(self, predictor: StatePredictor, state: SimState, q_rl: np.ndarray, recovering: bool,
                         prior: RLController) -> tuple[SimState, list]:
        """``state`` predicted over the recent plans' mean delay, the world meanwhile executing the plans handed
        over so far (each from its t0 on); and what the plan refines there: the prior's target, its generation,
        command and task command (``prior``: the world's prior's forecaster at ``state``)."""
        with self._cond:
            steps = delay_steps(self.delay.seconds, self.physics_dt)
            plans = [self._pending, self._latest]
        if steps > 0:  # (a latest plan that took effect after this state: the prior alone until it did)
            state = self.predicted_state(predictor, state, steps, recovering, lambda t: in_effect(plans, t), q_rl,
                                         prior)
            self.stats.predicted_delays.append(steps * self.physics_dt)
        return state, [prior.q_des, prior.generation, prior.current_command, prior.task_command]

    def _hand_over(self, applied: AppliedPlan, cycle_start: float, plan_start: float, plan_end: float) -> None:
        # where a planner's cycle goes: waiting for a newer world state, the plan (with its warm start), the rest
        self.stats.planner_cycles.append((plan_start - cycle_start, plan_end - plan_start,
                                          time.perf_counter() - cycle_start))
        with self._cond:
            newest = self._pending or self._latest
            if newest is not None and applied.source_time < newest.source_time:
                self.stats.superseded_plans += 1
                return
            delay = self._world_time + self.physics_dt - applied.source_time  # it reaches the world's next step
            self.delay.add(delay)
            self.stats.plan_delays.append(delay)
            self._pending = applied  # the world takes it at its next step at or after t0
            self._warm = applied.plan
            self.stats.plan_done_wall.append(time.perf_counter())

    def act(self, data: mujoco.MjData) -> np.ndarray:
        if self._error is not None:
            raise RuntimeError("the asynchronous planner thread failed") from self._error
        with self._cond:  # one plan per world step: the command offset and the targets from the same one
            self._world_time = float(data.time)
            if self._pending is not None and data.time + 1e-9 >= self._pending.plan.t0:
                self._latest, self._pending = self._pending, None
            latest = self._latest
        recovering = self.recovering(data)
        self.set_command_offset(None if recovering else latest, data.time)
        q_rl = self.prior.act(data)
        if not self.active:
            return q_rl
        offer = self.prior.stepped or not self.prior_in_loop  # prior in the loop: plans start at its steps
        context = self.snapshot_context(data.time) if offer else None
        with self._cond:
            if offer:
                sequence = 1 if self._snapshot is None else self._snapshot[0] + 1
                forecaster = self.prior.forecaster() if self.predictors is not None else None
                self._snapshot = (sequence, recovering, forecaster, SimState.from_data(data), q_rl.copy(),
                                  self.prior.generation, self.prior.current_command, self.prior.task_command, context,
                                  self.drift(), self.pushed(data.time))
                self._cond.notify()
        return self.executed(recovering, latest, data.time, q_rl)

    def end_episode(self) -> None:
        """Stop the planner threads and undo the process-wide settings (the world loop calls this)."""
        threads = getattr(self, "_threads", [])
        if threads:
            self._stop.set()
            with self._cond:
                self._cond.notify_all()
            for thread in threads:
                thread.join(timeout=30.0)
            self._threads = []
            self._process_settings.close()
            alive = [t.name for t in threads if t.is_alive()]
            if alive:
                raise RuntimeError(f"planner threads {alive} did not stop within 30 s")

    def close(self) -> None:
        self.end_episode()
        super().close()
