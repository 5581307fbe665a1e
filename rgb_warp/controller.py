"""Controllers the loop can run: the pure RL prior, and (see RLGuidedMPPI) the prior refined by MPPI."""
from __future__ import annotations

import gc
import sys
import threading
import time
from contextlib import ExitStack, contextmanager, nullcontext

import mujoco
import numpy as np
import torch

from rgb_warp.backends.base import SimState
from rgb_warp.costs import TaskCost
from rgb_warp.mppi import KnotMPPI, Plan, PlannerStats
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
        self.generation = 0  # how many targets the policy has produced: which prior target q_des is
        self.q_des = np.array(self.q_default, dtype=float)

    def act(self, data: mujoco.MjData) -> np.ndarray:
        if self.step_count % self.decimation == 0:
            self.q_des = self.prior.targets(data.qpos, data.qvel, self.command)
            self.generation += 1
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
        self.physics_dt = physics_dt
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
        self.next_plan_time = float(data.time)
        self.plan_times.clear()
        self.plan_latencies.clear()

    def planners(self) -> list[KnotMPPI]:
        return [self.planner]

    def planner_stats(self) -> PlannerStats:
        """The planners' statistics of this episode, merged."""
        merged = PlannerStats()
        for planner in self.planners():
            s = planner.stats
            merged.plans += s.plans
            merged.all_diverged_events += s.all_diverged_events
            merged.diverged_rollouts += s.diverged_rollouts
            merged.overflowed_rollouts += s.overflowed_rollouts
            merged.ess += s.ess
        return merged

    def _mean_knots(self, t: float, prior_knots: torch.Tensor, generation: int) -> torch.Tensor:
        """Host-side mean of the next plan: the previous plan shifted to start at t if it refined the same prior
        target (a warm start), else the prior's knots."""
        previous = self.plan
        if previous is None or not self.warm_start or previous.prior_step != generation:
            return prior_knots
        return previous.shifted_knots(t)

    def replan(self, state: SimState, prior_target: np.ndarray, generation: int,
               planner: KnotMPPI | None = None) -> Plan:
        planner = planner or self.planner
        H = planner.config.num_knots
        prior_knots = torch.as_tensor(prior_target, dtype=torch.float32).expand(H, -1)
        mean = self._mean_knots(state.time, prior_knots, generation)
        start = time.perf_counter()
        plan = planner.plan(state, mean, self._cost_fn)
        plan.base = prior_knots  # corrections are relative to the prior, across a warm-start chain
        plan.prior_step = generation
        self.plan_latencies.append(time.perf_counter() - start)
        self.plan_times.append(state.time)
        return plan

    def act(self, data: mujoco.MjData) -> np.ndarray:
        q_rl = self.rl.act(data)
        if self.cost.empty:
            return q_rl
        if self.plan is None or data.time + 1e-9 >= self.next_plan_time:
            self.plan = self.replan(SimState.from_data(data), self.rl.q_des, self.rl.generation)
            while self.next_plan_time <= data.time + 1e-9:
                self.next_plan_time += self.replan_period
        return self.plan.target_at(data.time).cpu().numpy().astype(float)


GIL_SWITCH_INTERVAL = 2e-4  # s, while an asynchronous episode runs (CPython's default: 5e-3)


@contextmanager
def _real_time_process():
    """Process-wide settings while a real-time world and planner threads share this process, undone on exit."""
    switch_interval, torch_threads = sys.getswitchinterval(), torch.get_num_threads()
    # the world (500 Hz) and the planners share the GIL: at CPython's default 5 ms switch interval a thread
    # that runs Python without releasing it can hold the other one up for longer than a world step
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    # one torch CPU thread: the host-side torch work here is batch-1 (the world's prior) or tiny (the plan's
    # table); with the 16-core GPU machine's default of 16 threads the world's prior forward took 2.2 ms
    # median, 19 ms p95 beside a planner thread, and the world stalled up to 28 ms (H100, 2026-12-14)
    torch.set_num_threads(1)
    # with torch, MuJoCo and Warp loaded a full garbage collection walks ~700k objects (measured 190 ms on
    # the 2-core CI CPU) while holding the GIL; the setup's objects outlive the episode, so move them out of
    # the collector's sight for the episode (collections then see only what the episode allocates)
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        sys.setswitchinterval(switch_interval)
        torch.set_num_threads(torch_threads)
        gc.unfreeze()


class AsyncRLGuidedMPPI(RLGuidedMPPI):
    """RGB as in the paper's implementation: the planner runs in its own thread, always from the latest
    world state; each finished plan is applied at once, evaluated at the current time, as a correction on
    the prior's current target. Before the first plan, and while the latest plan is older than its horizon,
    the prior acts alone (measured: 40 ms old corrections made the walk worse than pure RL). Use with a
    real-time loop.

    ``extra_planners``: more planners (own backend, own CUDA stream), each in its own thread, each taking the
    newest world state when it is free: K planners stagger and deliver up to K x the update rate of one while
    each plan keeps one planner's latency (on a GPU at small N most of a plan is launch latency, not work).
    A plan that finishes after one from a newer state is dropped.
    """

    def __init__(self, *args, extra_planners: tuple[KnotMPPI, ...] = (), **kwargs):
        super().__init__(*args, **kwargs)
        self._planners = [self.planner, *extra_planners]
        devices = {p.device for p in self._planners}
        if len(devices) != 1:
            raise ValueError(f"all planners of one controller must share a device, got {devices}")

    def planners(self) -> list[KnotMPPI]:
        return list(self._planners)

    def reset(self, data: mujoco.MjData) -> None:
        self.close()
        super().reset(data)
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._snapshot: tuple[int, SimState, np.ndarray, int] | None = None  # (sequence, state, prior, its step)
        self._taken = 0  # sequence number of the newest snapshot a planner took
        self._latest: tuple[Plan, np.ndarray] | None = None  # the newest plan and its per-physics-step corrections
        self._error: BaseException | None = None
        self.plan_done_wall: list[float] = []  # wall clock at each applied plan's completion
        self.planner_cycles: list[tuple[float, float, float]] = []  # (wait, plan, whole cycle) wall seconds
        self.superseded_plans = 0  # finished after a plan from a newer state: dropped
        self.staleness: list[float] = []  # simulated age of the latest plan at each physics step
        self.stale_steps = 0  # physics steps that fell back to the prior because the latest plan was too old
        self.max_staleness = self.planner.config.horizon
        self._table_steps = int(np.floor(self.max_staleness / self.physics_dt + 1e-9)) + 1
        self._threads: list[threading.Thread] = []
        if self.cost.empty:
            return
        self._prime(SimState.from_data(data))
        self._process_settings = ExitStack()  # undone in close()
        self._process_settings.enter_context(_real_time_process())
        for k, planner in enumerate(self._planners):
            thread = threading.Thread(target=self._work, args=(planner,), name=f"rgb-planner-{k}", daemon=True)
            thread.start()
            self._threads.append(thread)

    def _prime(self, state: SimState) -> None:
        """One discarded plan per planner before the world starts: CUDA-graph capture (and compilation) must
        not eat into the real-time episode, and two threads must not capture at once."""
        knots = torch.as_tensor(self.rl.q_des, dtype=torch.float32).expand(self.planner.config.num_knots, -1)
        for planner in self._planners:
            planner.plan(state, knots, self._cost_fn)
            planner.stats = PlannerStats()

    def _next_snapshot(self) -> tuple[SimState, np.ndarray, int] | None:
        with self._cond:
            while not self._stop.is_set():
                if self._snapshot is not None and self._snapshot[0] > self._taken:
                    self._taken = self._snapshot[0]
                    return self._snapshot[1:]
                self._cond.wait(timeout=0.1)
        return None

    def _work(self, planner: KnotMPPI) -> None:
        # own stream: the planners' graphs run concurrently on the GPU (torch's current stream is per thread)
        stream = torch.cuda.stream(torch.cuda.Stream(planner.device)) if planner.device.type == "cuda" else None
        try:
            with stream or nullcontext():
                while True:
                    cycle_start = time.perf_counter()
                    if (snapshot := self._next_snapshot()) is None:
                        break
                    plan_start = time.perf_counter()
                    plan = self.replan(*snapshot, planner=planner)
                    plan_end = time.perf_counter()
                    table = plan.corrections(plan.t0, self.physics_dt, self._table_steps).numpy().astype(float)
                    # where a planner's cycle goes: waiting for a newer world state, the plan (with its warm
                    # start), the host-side rest
                    self.planner_cycles.append((plan_start - cycle_start, plan_end - plan_start,
                                                time.perf_counter() - cycle_start))
                    with self._cond:
                        if self._latest is not None and plan.t0 < self._latest[0].t0:
                            self.superseded_plans += 1
                            continue
                        self._latest = (plan, table)
                        self.plan = plan  # the next warm start shifts this plan
                        self.plan_done_wall.append(time.perf_counter())
        except BaseException as exc:  # surfaced in act(): a dead planner must not go unnoticed
            self._error = exc

    def act(self, data: mujoco.MjData) -> np.ndarray:
        if self._error is not None:
            raise RuntimeError("the asynchronous planner thread failed") from self._error
        q_rl = self.rl.act(data)
        if self.cost.empty:
            return q_rl
        with self._cond:
            sequence = 1 if self._snapshot is None else self._snapshot[0] + 1
            self._snapshot = (sequence, SimState.from_data(data), q_rl.copy(), self.rl.generation)
            latest = self._latest
            self._cond.notify()
        if latest is None:
            return q_rl
        plan, table = latest
        age = data.time - plan.t0
        self.staleness.append(age)
        step = int(round(age / self.physics_dt))
        if step >= len(table):  # a plan older than its horizon is feedback on a past state: skip it
            self.stale_steps += 1
            return q_rl
        # the plan's correction rides on the prior's current target: a plan that finished after the prior
        # moved on (50 Hz) still corrects the new target instead of replaying the old one
        return q_rl + table[step]

    def close(self) -> None:
        threads = getattr(self, "_threads", [])
        if threads:
            self._stop.set()
            with self._cond:
                self._cond.notify_all()
            for thread in threads:
                thread.join(timeout=5.0)
            self._threads = []
            self._process_settings.close()
