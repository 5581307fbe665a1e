"""Controllers the loop can run: the pure RL prior, and (see RLGuidedMPPI) the prior refined by MPPI."""
from __future__ import annotations

import threading
import time

import mujoco
import numpy as np
import torch

from rgb_warp.backends.base import SimState
from rgb_warp.costs import TaskCost
from rgb_warp.mppi import KnotMPPI, Plan
from rgb_warp.prior import POLICY_DT, Policy, PriorController


class RLController:
    """Pure RL: the policy's joint target at 50 Hz, held between policy steps."""

    def __init__(self, policy: Policy, q_default: np.ndarray, command, physics_dt: float):
        self.policy = policy
        self.q_default = q_default
        self.command = np.asarray(command, dtype=float)
        self.decimation = int(round(POLICY_DT / physics_dt))
        self.reset(None)

    def reset(self, data: mujoco.MjData | None) -> None:
        self.prior = PriorController(self.policy, self.q_default)
        self.step_count = 0
        self.q_des = np.array(self.q_default, dtype=float)

    def act(self, data: mujoco.MjData) -> np.ndarray:
        if self.step_count % self.decimation == 0:
            self.q_des = self.prior.targets(data.qpos, data.qvel, self.command)
        self.step_count += 1
        return self.q_des


class RLGuidedMPPI:
    """RGB: the prior's target (50 Hz) is the mean of knot-MPPI, refined from the current state every
    1/replan_rate s of simulated time (synchronous mode). The applied target is the latest plan evaluated at
    the current time. With no active cost term it is exactly RLController.

    warm_start: between prior updates the next plan starts from the previous refined knots, time-shifted
    (Algorithm 1 of the paper keeps z̄ across planner iterations until the prior overwrites it).
    """

    def __init__(
        self,
        policy: Policy,
        q_default: np.ndarray,
        command,
        physics_dt: float,
        planner: KnotMPPI,
        cost: TaskCost,
        replan_rate: float = 280.0,
        warm_start: bool = True,
        cost_extras: dict | None = None,
    ):
        if replan_rate <= 0:
            raise ValueError(f"replan_rate must be > 0 Hz, got {replan_rate}")
        self.rl = RLController(policy, q_default, command, physics_dt)
        self.planner = planner
        self.cost = cost
        self.replan_period = 1.0 / replan_rate
        self.warm_start = warm_start
        self.cost_extras = cost_extras or {}
        self.plan_times: list[float] = []  # simulated start time of each plan
        self.plan_latencies: list[float] = []  # wall seconds per plan

    def reset(self, data: mujoco.MjData) -> None:
        self.rl.reset(data)
        self.start = torch.as_tensor(data.qpos.copy(), dtype=torch.float32, device=self.planner.device)
        # one callable per episode: a planner that graph-captured its iteration reuses it
        self._cost_fn = lambda rollout: self.cost(rollout, self.start, **self.cost_extras)
        self.plan = None
        self.prior_dirty = True
        self.next_plan_time = float(data.time)
        self.plan_times.clear()
        self.plan_latencies.clear()

    def _mean_knots(self, t: float, prior_knots: torch.Tensor, prior_updated: bool) -> torch.Tensor:
        """Host-side mean of the next plan: the prior's knots, or the previous plan shifted to start at t."""
        if self.plan is None or prior_updated or not self.warm_start:
            return prior_knots
        return self.plan.shifted_knots(t)

    def replan(self, state: SimState, prior_updated: bool) -> Plan:
        H = self.planner.config.num_knots
        prior_knots = torch.as_tensor(self.rl.q_des, dtype=torch.float32).expand(H, -1)
        mean = self._mean_knots(state.time, prior_knots, prior_updated)
        start = time.perf_counter()
        plan = self.planner.plan(state, mean, self._cost_fn)
        plan.base = prior_knots  # corrections are relative to the prior, across a warm-start chain
        self.plan_latencies.append(time.perf_counter() - start)
        self.plan_times.append(state.time)
        return plan

    def act(self, data: mujoco.MjData) -> np.ndarray:
        if self.rl.step_count % self.rl.decimation == 0:
            self.prior_dirty = True  # the prior's new target replaces the mean at the next plan
        q_rl = self.rl.act(data)
        if self.cost.empty:
            return q_rl
        if self.plan is None or data.time + 1e-9 >= self.next_plan_time:
            self.plan = self.replan(SimState.from_data(data), self.prior_dirty)
            self.prior_dirty = False
            while self.next_plan_time <= data.time + 1e-9:
                self.next_plan_time += self.replan_period
        return self.plan.target_at(data.time).cpu().numpy().astype(float)


class AsyncRLGuidedMPPI(RLGuidedMPPI):
    """RGB as in the paper's implementation: the planner runs in its own thread, always from the latest
    world state; each finished plan is applied at once, evaluated at the current time, as a correction on
    the prior's current target. Before the first plan, and while the latest plan is older than its horizon,
    the prior acts alone (measured: 40 ms old corrections made the walk worse than pure RL). Use with a
    real-time loop.
    """

    def reset(self, data: mujoco.MjData) -> None:
        self.close()
        super().reset(data)
        self._lock = threading.Lock()
        self._new_state = threading.Event()
        self._stop = threading.Event()
        self._snapshot: tuple[SimState, bool] | None = None
        self._latest: Plan | None = None
        self._error: BaseException | None = None
        self.plan_done_wall: list[float] = []  # wall clock at each plan's completion
        self.staleness: list[float] = []  # simulated age of the latest plan at each physics step
        self.stale_steps = 0  # physics steps that fell back to the prior because the latest plan was too old
        self.max_staleness = self.planner.config.horizon
        if not self.cost.empty:
            self._thread = threading.Thread(target=self._work, name="rgb-planner", daemon=True)
            self._thread.start()

    def _work(self) -> None:
        try:
            while not self._stop.is_set():
                if not self._new_state.wait(timeout=0.1):
                    continue
                with self._lock:
                    state, prior_dirty = self._snapshot
                    self._snapshot = (state, False)
                    self._new_state.clear()
                plan = self.replan(state, prior_dirty)
                with self._lock:
                    self._latest = plan
                    self.plan = plan  # the next warm start shifts this plan
                self.plan_done_wall.append(time.perf_counter())
        except BaseException as exc:  # surfaced in act(): a dead planner must not go unnoticed
            self._error = exc

    def act(self, data: mujoco.MjData) -> np.ndarray:
        if self._error is not None:
            raise RuntimeError("the asynchronous planner thread failed") from self._error
        prior_step = self.rl.step_count % self.rl.decimation == 0
        q_rl = self.rl.act(data)
        if self.cost.empty:
            return q_rl
        with self._lock:
            dirty = prior_step or (self._snapshot is not None and self._snapshot[1])
            self._snapshot = (SimState.from_data(data), dirty)
            plan = self._latest
        self._new_state.set()
        if plan is None:
            return q_rl
        age = data.time - plan.t0
        self.staleness.append(age)
        if age > self.max_staleness:  # a plan older than its horizon is feedback on a past state: skip it
            self.stale_steps += 1
            return q_rl
        # the plan's correction rides on the prior's current target: a plan that finished after the prior
        # moved on (50 Hz) still corrects the new target instead of replaying the old one
        return (q_rl + plan.correction_at(data.time).numpy()).astype(float)

    def close(self) -> None:
        thread = getattr(self, "_thread", None)
        if thread is not None:
            self._stop.set()
            thread.join(timeout=5.0)
            self._thread = None
