"""The batched synchronous runner: E closed-loop episodes stepped together.

Per physics step (all episodes share the clock, so when the prior steps and when a plan is due are decided once,
on the host, exactly as SyncRGB decides them): the prior, batched over E on the planner's device, at its 50 Hz
steps; a plan for all E episodes at once when due (one rollout batch of E x N worlds from E start states, costs
[E, N], weights and knot updates per episode, each episode its own noise stream); the executed target of each
episode (its latest plan's refined target shifted by how far its prior's target moved, as RGBController.apply);
one physics step of the E worlds. Trajectories and fall flags stay on the device until the end.
"""
from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import torch

from rgb_warp.backends.base import with_index
from rgb_warp.batched.worlds import WORLDS, MujocoWorlds, WarpWorlds
from rgb_warp.config import resolve_backend
from rgb_warp.controllers.rgb import RGBStats, table_steps
from rgb_warp.controllers.sync import REPLAN_RATE, ReplanSchedule
from rgb_warp.costs import CostTerm, TaskCost
from rgb_warp.factory import Setup, make_backend
from rgb_warp.foresight import BatchForesight, decide, forecast_model
from rgb_warp.guidance import command_limits, guided_commands, guides, lateral_reference
from rgb_warp.loop import FALL_HEIGHT, Trajectory, perturbed_start
from rgb_warp.mppi import KnotMPPI, MPPIConfig, PlannerStats, _host_matrix
from rgb_warp.prior import POLICY_DT, BatchGaitClock
from rgb_warp.recovery import RecoveryGate, blended
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.rollout_prior import RolloutPrior
from rgb_warp.schedules import PerEpisode
from rgb_warp.tasks import Task, reference_at


@dataclass(frozen=True)
class Episode:
    task: Task
    seed: int = 0
    joint_noise: float = 0.02  # the seeded start's joint-angle noise [rad] (run_episode's default)


@dataclass
class EpisodeResult:
    """One episode of a batch: its trajectory and what metrics.planner_metrics reads of a controller."""

    trajectory: Trajectory
    stats: RGBStats = field(default_factory=RGBStats)
    planner: PlannerStats | None = None
    backend: str = ""
    graph_mode: str = ""
    batch_size: int = 1
    world: str = "mujoco"
    world_graph_mode: str = "none"  # "step": the worlds replay one graph per physics step

    def planner_stats(self) -> PlannerStats:
        return self.planner or PlannerStats()

    def labels(self) -> dict:
        """What a record of this episode says about how it ran."""
        return {"engine": "batched", "batch_size": self.batch_size, "world": self.world,
                "world_graph_mode": self.world_graph_mode}


def cost_signature(task: Task) -> tuple:
    """What episodes of one batch must share: each term's name, weight, terminal flag and which parameters it
    sets (their values may differ per episode)."""
    return tuple((t.name, t.weight, t.terminal, tuple(sorted(t.params))) for t in task.cost().terms)


def batched_cost(tasks: Sequence[Task], num_samples: int) -> TaskCost:
    """One TaskCost for a batch: a parameter that differs between episodes becomes PerEpisode."""
    signatures = {cost_signature(t) for t in tasks}
    if len(signatures) > 1:
        raise ValueError(f"episodes of one batch must have the same cost terms, weights and parameter names; got "
                         f"{sorted(signatures)}")
    costs = [t.cost() for t in tasks]
    terms = []
    for k, term in enumerate(costs[0].terms):
        params = {}
        for name, value in term.params.items():
            values = [c.terms[k].params[name] for c in costs]
            params[name] = value if all(v == value for v in values) else PerEpisode(values, num_samples)
        terms.append(CostTerm(term.name, term.weight, params, term.terminal))
    return TaskCost(terms)


def _policy_step_times(policy_steps: int, dt: float) -> np.ndarray:
    return np.arange(policy_steps) * int(round(POLICY_DT / dt)) * dt


def _command_table(tasks: Sequence[Task], policy_steps: int, dt: float, device) -> torch.Tensor:
    """The task commands [K, E, 3] (float64) of every policy step: RLController's schedule, precomputed."""
    times = _policy_step_times(policy_steps, dt)
    commands = np.array([[task.command(t) for task in tasks] for t in times], dtype=float).reshape(-1, len(tasks), 3)
    return torch.as_tensor(commands, dtype=torch.float64, device=device)


def _line_table(tasks: Sequence[Task], starts, policy_steps: int, dt: float, device) -> torch.Tensor:
    """The lateral references [K, E] (float64) the guidance steers toward at every policy step (EpisodeGuidance)."""
    times = _policy_step_times(policy_steps, dt)
    lines = [reference_at(lateral_reference(task), times, float(start.qpos[1])) for task, start in zip(tasks, starts)]
    return torch.as_tensor(np.stack(lines, axis=1), dtype=torch.float64, device=device)


def _make_worlds(world: str, setup: Setup, episodes: Sequence[Episode], device):
    starts = [perturbed_start(setup.world, ep.seed, ep.joint_noise) for ep in episodes]
    return engine_worlds(world, setup.world, starts, [ep.task.pushes for ep in episodes], device), starts


def engine_worlds(world: str, model, starts, pushes, device, forecast: bool = False):
    """Worlds of the engine ``world``; forecast: MuJoCo's flag a non-finite state instead of raising (Warp's
    always flag it)."""
    if world == "mujoco":
        return MujocoWorlds(model, starts, pushes, forecast=forecast)
    return WarpWorlds(model, starts, pushes, device)


def make_foresight(world: str, setup: Setup, starts, seconds: float, which: str, device) -> BatchForesight:
    """Forecast worlds (two per episode: with the plan, the prior alone) of the batch's engine on the model
    ``which`` (RecoveryConfig.foresight_model), and their prior."""
    starts = [*starts, *starts]
    model = forecast_model(setup.world, setup.planner_model, which)
    worlds = engine_worlds(world, model, starts, [()] * len(starts), device, forecast=True)
    prior = RolloutPrior(setup.policy, setup.info.q_default, len(starts), device, row_by_row=device.type == "cpu")
    return BatchForesight(worlds, prior, BatchGaitClock, seconds, float(model.opt.timestep))


def run_batch(setup: Setup, episodes: Sequence[Episode], kind: str = "rgb", planner: MPPIConfig | None = None,
              backend: str = "mujoco", world: str | None = None, device: str | None = None,
              replan_rate: float = REPLAN_RATE, warm_start: bool = True, robustness: RobustnessConfig | None = None,
              progress=None) -> list[EpisodeResult]:
    """Run the episodes together (sync mode) with pure RL (``kind`` 'rl') or RGB; one EpisodeResult each.

    world: the worlds' physics, 'mujoco' (host) or 'warp' (default: warp when the planner backend is warp on a
    GPU, else mujoco). The episodes must share a duration and cost structure (batched_cost); planner.seed is
    replaced by each episode's seed; ``robustness``: as make_controller's (the recovery gate; RGB's lateral
    command guidance). The prior-in-the-loop mode is not batched."""
    return prepare_batch(setup, episodes, kind, planner, backend, world, device, replan_rate, warm_start,
                         robustness).run(progress)


@dataclass
class PreparedBatch:
    """A batch built (worlds, prior, planner, forecasts; CUDA graphs captured) and not yet run: run_batch in two
    halves, so that several batches can be built one after the other and then run at once (run_concurrently)."""

    loop: _Loop
    steps: int
    backend: str
    graph_mode: str
    device: torch.device

    @property
    def eager_warp_worlds(self) -> bool:
        """Whether its MuJoCo Warp worlds or forecast worlds step without a CUDA graph (their capture failed)."""
        worlds = [self.loop.worlds] + ([self.loop.foresight.worlds] if self.loop.foresight is not None else [])
        return any(w.name == "warp" and w.graph_mode == "none" for w in worlds)

    def run(self, progress=None) -> list[EpisodeResult]:
        """The batch's episodes (on torch's current CUDA stream, which its Warp launches follow)."""
        wall = time.perf_counter()
        self.loop.run(self.steps, progress)
        wall = time.perf_counter() - wall
        return self.loop.results(wall, self.backend, self.graph_mode)


def prepare_batch(setup: Setup, episodes: Sequence[Episode], kind: str = "rgb", planner: MPPIConfig | None = None,
                  backend: str = "mujoco", world: str | None = None, device: str | None = None,
                  replan_rate: float = REPLAN_RATE, warm_start: bool = True,
                  robustness: RobustnessConfig | None = None) -> PreparedBatch:
    """Everything of run_batch before its loop (the same arguments and checks)."""
    episodes = list(episodes)
    if not episodes:
        raise ValueError("run_batch needs at least one episode")
    if kind not in ("rl", "rgb"):
        raise ValueError(f"unknown controller {kind!r}; choose 'rl' or 'rgb'")
    durations = {ep.task.duration for ep in episodes}
    if len(durations) > 1:
        raise ValueError(f"episodes of one batch must share a duration, got {sorted(durations)}")
    config = planner or MPPIConfig()
    if config.prior_in_loop:
        raise ValueError("the batched runner does not run the prior-in-the-loop mode; run those episodes one by "
                         "one (scripts/evaluate.py --engine episodes)")
    config.check_warm_start(warm_start)
    schedule = ReplanSchedule(replan_rate)  # checks the rate before anything is built
    backend = resolve_backend(backend)
    device = with_index(torch.device(device or ("cuda" if backend == "warp" and torch.cuda.is_available() else "cpu")))
    world = world or ("warp" if backend == "warp" and device.type == "cuda" else "mujoco")
    if world not in WORLDS:
        raise ValueError(f"unknown world engine {world!r}; choose from {WORLDS}")
    if backend == "mujoco" and device.type != "cpu":
        raise ValueError("the mujoco backend plans on the CPU; use backend 'warp' for a GPU")
    tasks = [ep.task for ep in episodes]
    E, dt = len(episodes), float(setup.world.opt.timestep)
    steps = int(round(durations.pop() / dt))
    decimation = int(round(POLICY_DT / dt))
    worlds, starts = _make_worlds(world, setup, episodes, device)
    robustness = robustness or RobustnessConfig()
    foresight = robustness.recovery.foresight_seconds("sync") if kind == "rgb" else 0.0
    # the command and line tables reach as far as a forecast from the episode's last step
    policy_steps = math.ceil((steps + round(foresight / dt)) / decimation) + 1
    commands = _command_table(tasks, policy_steps, dt, device)
    prior = RolloutPrior(setup.policy, setup.info.q_default, E, device, row_by_row=device.type == "cpu")
    active = kind == "rgb" and not tasks[0].cost().empty
    if active:
        robustness.check_task(tasks[0])  # before the planner is built; the batch's tasks share their cost terms
    mppi = _batch_planner(setup, tasks, config, backend, device, [ep.seed for ep in episodes]) if active else None
    if mppi is not None:
        mppi.reset(np.stack([s.qpos for s in starts]))
    guided = active and guides(robustness.guidance, tasks[0])  # the batch's tasks share their cost terms
    limits = tuple(x.to(device) for x in command_limits(setup.policy.meta.command_ranges))  # no copy per step
    guidance = (robustness.guidance, _line_table(tasks, starts, policy_steps, dt, device), limits) if guided else None
    gate = RecoveryGate(robustness.recovery, dt)
    forecasts = make_foresight(world, setup, starts, foresight, robustness.recovery.foresight_model, device) \
        if active and foresight > 0 else None
    loop = _Loop(worlds, prior, mppi, gate, commands, guidance, dt, decimation, schedule, warm_start, E, device,
                 forecasts)
    return PreparedBatch(loop, steps, backend if mppi is not None else "", mppi.graph_mode if mppi is not None else "",
                         device)


def _batch_planner(setup: Setup, tasks, config: MPPIConfig, backend: str, device, seeds) -> KnotMPPI:
    E = len(tasks)
    rollouts = make_backend(backend, setup.planner_model, config, device=str(device), num_starts=E)
    return KnotMPPI(config, rollouts, setup.info.joint_names, torch.tensor(setup.info.joint_range),
                    batched_cost(tasks, config.num_samples), setup.gains(), seeds=seeds)


class _Loop:
    """The batch's control loop (one instance per run_batch)."""

    def __init__(self, worlds, prior, planner, gate, commands, guidance, dt, decimation, schedule, warm_start, E,
                 device, foresight: BatchForesight | None = None):
        self.worlds, self.prior, self.planner, self.gate = worlds, prior, planner, gate
        self.foresight = foresight
        self.shielded_until = torch.full((E,), -math.inf, dtype=torch.float64, device=device)
        self.shielded_steps = torch.zeros(E, dtype=torch.long, device=device)
        self.commands, self.guidance = commands, guidance  # guidance: (GuidanceConfig, lines [K, E], limits) or None
        self.clock = BatchGaitClock(E, device)
        self.dt, self.decimation, self.schedule, self.warm_start = dt, decimation, schedule, warm_start
        self.E, self.device = E, device
        self.alive = torch.ones(E, dtype=torch.bool, device=worlds.device)
        self.fall_step = torch.full((E,), -1, dtype=torch.long, device=worlds.device)
        self.recovery_steps = torch.zeros(E, dtype=torch.long, device=worlds.device)
        self.plan_times: list[float] = []
        self.plan_latencies: list[float] = []  # s of each batch plan: CPU wall time, or GPU time by CUDA events
        self._plan_events: list[tuple] = []  # CUDA (start, end) per plan, read once at the end (no sync per plan)
        self.plan_stats: list[torch.Tensor] = []  # [E, 5] per plan, on the device

    def run(self, steps: int, progress) -> None:
        E, nq = self.E, self.worlds.qpos.shape[1]
        J = self.prior.num_joints
        record = lambda *shape: torch.zeros(steps, E, *shape, dtype=self.worlds.qpos.dtype, device=self.worlds.device)
        self.qpos, self.vel, self.q_des = record(nq), record(3), record(J)
        self.time = np.zeros(steps)
        t, generation, latest = 0.0, 0, None  # a seeded start is at t = 0 (run_episode's)
        self.schedule.reset(t)
        for i in range(steps):
            qpos, qvel = self.worlds.qpos, self.worlds.qvel
            if self.planner is not None:  # before the prior's step, whose guided command sees a push (as RGBController)
                recovering = self.gate.update(t, qvel, qpos)
                self.recovery_steps += recovering & self.alive
            if i % self.decimation == 0:
                k = i // self.decimation
                command = self._command(k, qpos, t)  # float64: the clock's arithmetic
                phase = self.clock.update(command)
                command = command.float()  # what the policy and the plans' cost context see
                q_rl = self.prior.targets(qpos.to(self.device, torch.float32), qvel.to(self.device, torch.float32),
                                          command, phase.float())
                generation += 1
            q_des = q_rl.double()
            if self.planner is not None:
                if latest is None or self.schedule.due(t):
                    latest = self._plan(t, q_rl, generation, command, self.commands[k], latest)
                    self.schedule.planned(t)
                q_des = blended(self.gate.share.to(self.device), recovering.to(self.device), q_des,
                                self._apply(latest, t, q_rl), self.gate.config.clip)
                if self.foresight is not None:
                    q_des = self._foreseen(i, t, q_des, q_rl, recovering.to(self.device), latest)
            self.time[i] = t
            self.qpos[i], self.vel[i] = qpos, qvel[:, :3]
            self.q_des[i] = q_des.to(self.q_des.device, self.q_des.dtype)
            self.worlds.step(q_des.to(self.worlds.device), self.alive, t)
            t += self.dt  # as mj_step advances data.time
            fallen = self.alive & (self.worlds.qpos[:, 2] < FALL_HEIGHT)
            self.fall_step = torch.where(fallen, i, self.fall_step)
            self.alive = self.alive & ~fallen
            if progress is not None:
                progress(i + 1, steps)
        self.worlds.check(self.alive)

    def _command(self, k: int, qpos: torch.Tensor, t: float) -> torch.Tensor:
        """[R, 3] float64 the command each episode's prior gets at policy step k, time t (RLController.act's); qpos
        [R, nq] (R a multiple of E: the forecasts' rows, the episodes repeated)."""
        copies = qpos.shape[0] // self.E
        commands = self.commands[k].repeat(copies, 1)
        if self.guidance is None:
            return commands
        config, lines, limits = self.guidance
        asks_gate = config.pushed_max_speed is not None and self.gate.config.speed > 0  # gate off: never pushed
        pushed = self.gate.pushed(t).repeat(copies) if asks_gate else None  # only where it is read
        return guided_commands(config, commands, qpos.to(self.device, torch.float64), lines[k].repeat(copies), limits,
                               pushed)

    def _foreseen(self, i: int, t: float, q_des: torch.Tensor, q_rl: torch.Tensor, recovering: torch.Tensor,
                  latest) -> torch.Tensor:
        """The executed targets with foresight (RGBController.foreseen, batched): at the prior's steps the forecasts
        of the episodes recovering from a push decide this policy period."""
        if self.gate.config.foresight_shield == "window":  # a shield until the gate closes, no forecasts meanwhile
            window = torch.isposinf(self.shielded_until)
            self.shielded_until = torch.where(window & ~recovering, -math.inf, self.shielded_until)
        if i % self.decimation == 0 and self.gate.config.forecasts_at(t):
            needed = self.alive.to(self.device) & self.gate.pushed(t).to(self.device) & \
                ~torch.isposinf(self.shielded_until)
            if bool(needed.any()):
                k, share, clip = i // self.decimation, self.gate.share.to(self.device), self.gate.config.clip
                planned = lambda ahead, q: blended(share, recovering, q.double(), self._apply(latest, t + ahead, q),
                                                   clip)
                command_at = lambda ahead, qpos: self._command(k + ahead, qpos, t)
                plan_falls, prior_falls = self.foresight.falls(self.worlds, needed, self.prior, self.clock,
                                                               torch.cat([q_des, q_rl.double()]), planned, command_at)
                shielded, whole = decide(needed & plan_falls.to(self.device), prior_falls.to(self.device),
                                         needed & recovering)
                self.gate.keep_whole_correction(whole)
                kept = torch.where(needed, -math.inf, self.shielded_until)  # a window shield still holding stays
                self.shielded_until = torch.where(shielded, self.gate.config.shield_end(t, recovering), kept)
        shielded = t < self.shielded_until
        self.shielded_steps += shielded & self.alive.to(self.device)
        return torch.where(shielded[:, None], q_rl.double(), q_des)

    def _plan(self, t: float, q_rl: torch.Tensor, generation: int, command: torch.Tensor, task_command: torch.Tensor,
              latest):
        """Plans for all episodes from their worlds' states; the mean is each episode's previous plan shifted to
        t while the prior's target holds, else the prior's knots plus MPPIConfig.carry of the previous plan's
        correction (RGBController.mean_knots)."""
        H = self.planner.config.num_knots
        prior_knots = q_rl[:, None].expand(-1, H, -1)
        mean = prior_knots
        same_target = latest is not None and latest.generation == generation
        if latest is not None and self.warm_start and (same_target or self.planner.config.carry > 0):
            shifted = latest.evaluate([t - latest.t0 + kt for kt in latest.knot_times], self.planner)
            mean = shifted if same_target else self.planner.carried_mean(
                prior_knots, shifted - latest.prior_target[:, None], task_command)
        start = time.perf_counter()
        start_event = _record_event(self.device)
        drift = self.gate.average.to(self.device, torch.float32)  # the pelvis' average velocity (gate.update's)
        knots, _, stats = self.planner.plan_batch(self.worlds.start_states(t), mean.contiguous(),
                                                  prior_knots.contiguous(), command, drift,
                                                  task_command.to(self.device, torch.float32),
                                                  self.gate.pushed(t).to(self.device))
        if self.device.type == "cpu":  # a CPU plan is done when it returns
            self.plan_latencies.append(time.perf_counter() - start)
        else:  # a GPU plan is timed on the GPU: a host clock here would need a sync per plan
            self._plan_events.append((start_event, _record_event(self.device)))
        self.plan_times.append(t)
        self.plan_stats.append(stats.clone())
        plan = _BatchPlan(t, knots.clone(), self.planner.knot_times_host.double().tolist(), q_rl.clone(),
                          generation)
        steps = table_steps(self.planner.config.horizon, self.dt)
        plan.table = plan.evaluate([k_ * self.dt for k_ in range(steps)], self.planner)
        return plan

    def _apply(self, plan, t: float, q_rl: torch.Tensor) -> torch.Tensor:
        step = int(round((t - plan.t0) / self.dt))
        if step >= plan.table.shape[1]:
            return q_rl.double()  # older than its horizon: the prior acts alone
        return plan.table[:, step].double() + (q_rl - plan.prior_target).double()

    def results(self, wall: float, backend: str, graph_mode: str) -> list[EpisodeResult]:
        if self._plan_events:
            torch.cuda.synchronize(self.device)
            self.plan_latencies = [start.elapsed_time(end) * 1e-3 for start, end in self._plan_events]
        fall_step, recovery_steps = self.fall_step.cpu().numpy(), self.recovery_steps.cpu().numpy()
        shielded_steps = self.shielded_steps.cpu().numpy()
        qpos, vel, q_des = (x.cpu().double().numpy() for x in (self.qpos, self.vel, self.q_des))
        stats = torch.stack(self.plan_stats).cpu().numpy() if self.plan_stats else np.zeros((0, self.E, 5))
        out = []
        for e in range(self.E):
            fell = fall_step[e] >= 0
            n = fall_step[e] + 1 if fell else len(self.time)
            traj = Trajectory(time=self.time[:n], qpos=qpos[:n, e], base_pos=qpos[:n, e, 0:3],
                              base_quat=qpos[:n, e, 3:7], base_lin_vel=vel[:n, e], q_des=q_des[:n, e], fell=bool(fell),
                              fall_time=float(self.time[n - 1] + self.dt) if fell else None, wall_time=wall,
                              real_time_factor=len(self.time) * self.dt / wall, act_time=np.zeros(0))
            result = EpisodeResult(traj, batch_size=self.E, backend=backend, graph_mode=graph_mode,
                                   world=self.worlds.name, world_graph_mode=self.worlds.graph_mode)
            if self.planner is not None:
                planned = [p for p, pt in enumerate(self.plan_times) if pt < self.time[n - 1] + 1e-9]
                s = stats[planned, e]
                result.stats = RGBStats(plan_times=[self.plan_times[p] for p in planned],
                                        plan_latencies=[self.plan_latencies[p] for p in planned
                                                        if p < len(self.plan_latencies)],
                                        recovery_steps=int(recovery_steps[e]),
                                        shielded_steps=int(shielded_steps[e]))
                result.planner = PlannerStats(len(planned), int((s[:, 3] == 0).sum()), int(s[:, 1].sum()),
                                              int(s[:, 2].sum()), s[:, 0].tolist(), s[:, 4].tolist())
            out.append(result)
        return out


def _record_event(device: torch.device):
    """A timing event recorded on device's current stream (None on the CPU)."""
    if device.type != "cuda":
        return None
    event = torch.cuda.Event(enable_timing=True)
    event.record(torch.cuda.current_stream(device))
    return event


@functools.lru_cache(maxsize=1024)
def _device_matrix(knot_times: tuple, times: tuple, kind: str, dtype: torch.dtype, device: torch.device):
    """Plan._eval's matrix on the plans' device, cached: the loop asks at a few offsets only, and a fresh
    host->device copy per plan would wait for the GPU each time."""
    return _host_matrix(knot_times, times, kind, dtype).to(device)


@dataclass
class _BatchPlan:
    t0: float
    knots: torch.Tensor  # [E, H, J] refined
    knot_times: list[float]
    prior_target: torch.Tensor  # [E, J] the prior's target the plan refines
    generation: int
    table: torch.Tensor | None = None  # [E, steps, J] refined targets at t0 + k dt

    def evaluate(self, times: list[float], planner: KnotMPPI) -> torch.Tensor:
        """The refined knots' spline at times relative to t0: [E, len(times), J] (Plan._eval, batched)."""
        W = _device_matrix(tuple(self.knot_times), tuple(round(x, 9) for x in times), planner.config.interpolation,
                           self.knots.dtype, self.knots.device)
        E, H, J = self.knots.shape  # one 2-D product over all episodes, as Plan._eval's (the same rounding)
        return (W @ self.knots.transpose(0, 1).reshape(H, E * J)).view(len(times), E, J).transpose(0, 1)
