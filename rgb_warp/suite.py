"""The robustness suite: pure RL and RGB on the same seeds over priors x tasks x pushes, with a verdict per cell.

A cell holds for RGB when it survives at least as often as pure RL and, where the task has a cost, tracks it
better (its tracking metric's mean over the surviving episodes is lower than pure RL's). Where RGB survives less
often, the cell also gets the one-sided Fisher exact p-value of that difference: with 5 seeds a cell on the edge
of a fall can differ by 2 of 5 between two runs of the same controller (p = 0.26), 0 of 5 against 5 of 5 cannot
(p = 0.004).
"""
from __future__ import annotations

import itertools
import math
import os
import re
import time
from dataclasses import dataclass, replace

import numpy as np

from rgb_warp.config import LoopConfig, PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup, make_controller
from rgb_warp.loop import run_task
from rgb_warp.metrics import episode_record
from rgb_warp.mppi import MPPIConfig
from rgb_warp.prior import GAIT_PERIOD, POLICY_DT
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.tasks import Task, get_task, lane_change, turn


@dataclass(frozen=True)
class Case:
    prior: str
    task: Task
    push: str  # label of the disturbance ("none" or e.g. "left 30 N s @ 2.5 s")
    seed: int

    @property
    def cell(self) -> tuple[str, str, str]:
        return self.prior, self.task.name, self.push


def push_label(push: Push | None) -> str:
    if push is None:
        return "none"
    fx, fy, _ = push.force
    direction = ("left" if fy > 0 else "right") if abs(fy) > abs(fx) else ("forward" if fx > 0 else "backward")
    when = f"phase {push.phase:.2f} after {push.time:g} s" if push.phase is not None else f"{push.time:g} s"
    return f"{direction} {push.impulse_ns:.0f} N s @ {when}"


def _grid(priors, tasks, pushes, seeds) -> list[Case]:
    cases = []
    for prior, task, push, seed in itertools.product(priors, tasks, pushes, seeds):
        episode = task if push is None else task.with_(pushes=task.pushes + (push,))
        cases.append(Case(prior, episode, push_label(push), seed))
    return cases


def _short(name: str, duration: float) -> Task:
    return replace(get_task(name), duration=duration)


def smoke() -> list[Case]:
    """The smallest case (CI): one prior, one short task with a push, one seed."""
    return _grid(["fastsac"], [_short("straight_walk", 1.0)], [Push.impulse(0.5, 10.0, "left")], [0])


def robust(seeds: int = 5) -> list[Case]:
    """The CPU default: both priors x straight walk, a lane change of 0.3 m, standing x no push and a 30 N s push
    to the left at 2 s (4 s after it to show what each controller does with it)."""
    tasks = [_short("straight_walk", 6.0), lane_change(0.3, at=0.5, over=1.0, duration=6.0), _short("stand", 4.0)]
    pushes = [None, Push.impulse(2.0, 30.0, "left")]
    return _grid(["fastsac", "ppo"], tasks, pushes, range(seeds))


def full(seeds: int = 5, phases: int = 2) -> list[Case]:
    """The GPU grid: both priors x walks at 1.0 and 0.5 m/s, lane changes of +-0.1/0.3/0.5 m, turns both ways,
    standing, the squat x no push and pushes of 10/20/40 N s left, right, forward, backward, the walks' at
    ``phases`` evenly spaced gait phases (2: 0 and 0.5; a weakness can sit at one phase of the stride)."""
    steps_per_period = round(GAIT_PERIOD / POLICY_DT)
    if not 1 <= phases <= steps_per_period:
        raise ValueError(f"phases must be 1 to {steps_per_period} (the policy steps of a gait period), got {phases}")
    walks = [_short("straight_walk", 6.0), _short("slow_walk", 6.0)]
    walks += [lane_change(d, duration=6.0) for d in (-0.5, -0.3, -0.1, 0.1, 0.3, 0.5)]
    walks += [turn(0.5), turn(-0.5)]
    still = [_short("stand", 6.0), get_task("squat")]  # the gait clock is parked: pushes at a time, not a phase
    directions = ("left", "right", "forward", "backward")
    at_phase = [Push.impulse(3.0, i, d, phase=p) for i in (10.0, 20.0, 40.0) for d in directions
                for p in (k / phases for k in range(phases))]
    at_time = [Push.impulse(3.0, i, d) for i in (10.0, 20.0, 40.0) for d in directions]
    return (_grid(["fastsac", "ppo"], walks, [None, *at_phase], range(seeds))
            + _grid(["fastsac", "ppo"], still, [None, *at_time], range(seeds)))


def pushes(seeds: int = 5) -> list[Case]:
    """Large pushes (beyond the robust grid, where the paper's mode was seen to fall while RL survives): both
    priors x the straight walk (6 s) x 40 and 60 N s left, right and backward at 2 s."""
    grid = [Push.impulse(2.0, i, d) for i in (40.0, 60.0) for d in ("left", "right", "backward")]
    return _grid(["fastsac", "ppo"], [_short("straight_walk", 6.0)], grid, range(seeds))


SUITES = {"smoke": smoke, "robust": robust, "pushes": pushes, "full": full}


def _worker_init(cores_per_worker: int, counter) -> None:
    """Pin each worker to its own cores: MuJoCo's rollout pool sizes itself from the affinity mask."""
    import torch

    torch.set_num_threads(1)
    available = sorted(os.sched_getaffinity(0))
    with counter.get_lock():
        k, counter.value = counter.value, counter.value + 1
    if len(available) >= 2 * cores_per_worker:
        k %= len(available) // cores_per_worker
        os.sched_setaffinity(0, available[k * cores_per_worker:(k + 1) * cores_per_worker])


_SETUPS: dict = {}  # per process: the priors' setups, loaded once for all the jobs a worker runs


def _setup(prior: str):
    if prior not in _SETUPS:
        _SETUPS[prior] = load_setup(prior, planner=PlannerModelConfig().options())
    return _SETUPS[prior]


SYNC = LoopConfig(mode="sync")


def check_suite_loop(loop: LoopConfig, engine: str) -> None:
    """A suite runs in sync mode (deterministic); a plan delay only episode by episode."""
    if loop.mode != "sync":
        raise ValueError(f"a suite runs in sync mode (a plan_delay simulates async planners), got mode {loop.mode!r}")
    if engine == "batched" and loop.plan_delay > 0:
        raise ValueError("the batched engine does not simulate a plan delay: use engine 'episodes'")


@dataclass(frozen=True)
class EpisodeJob:
    """One episode of a suite (engine 'episodes'): picklable, for worker processes and Ray tasks."""

    case: Case
    kind: str
    planner_config: MPPIConfig
    backend: str = "mujoco"
    robustness: RobustnessConfig | None = None
    loop: LoopConfig = SYNC  # sync mode; a plan_delay simulates async planners' latency

    def run(self) -> dict:
        """The episode in sync mode: the metrics dict of run_warp.py."""
        case, setup = self.case, _setup(self.case.prior)
        controller = make_controller(setup, case.task, self.kind, replace(self.planner_config, seed=case.seed),
                                     self.backend, self.loop, self.robustness)
        try:
            traj = run_task(setup.world, controller, case.task, seed=case.seed)
        finally:
            controller.close()
        return episode_record(traj, case.task, controller, controller=self.kind, seed=case.seed, policy=case.prior,
                              push=case.push, mode="sync")


@dataclass(frozen=True)
class BatchJob:
    """One batch of a suite (engine 'batched', see ``batches``): its episodes' records when run."""

    kind: str
    cases: tuple[Case, ...]
    planner_config: MPPIConfig
    backend: str = "mujoco"
    robustness: RobustnessConfig | None = None

    def run(self) -> list[dict]:
        """The batch (sync mode): the same records as EpisodeJob.run gives, with the batch's labels."""
        return self.records(self.prepare().run())

    def prepare(self):
        """The batch built, not run (rgb_warp.batched.PreparedBatch)."""
        from rgb_warp.batched.runner import Episode, prepare_batch

        return prepare_batch(_setup(self.cases[0].prior), [Episode(c.task, c.seed) for c in self.cases], self.kind,
                             self.planner_config, self.backend, robustness=self.robustness)

    def records(self, results) -> list[dict]:
        """The records of the batch's EpisodeResults."""
        return [episode_record(result.trajectory, case.task, result, controller=self.kind, seed=case.seed,
                               policy=case.prior, push=case.push, mode="sync", **result.labels())
                for case, result in zip(self.cases, results)]


ENGINES = ("episodes", "batched")


KINDS = ("rl", "rgb")


def run_key(case: Case, kind: str) -> tuple:
    """An episode's identity in a suite; record_key gives the same for its record."""
    return case.prior, case.task.name, case.push, case.seed, kind


def record_key(record: dict) -> tuple:
    return record["policy"], record["experiment"], record["push"], record["seed"], record["controller"]


def episode_jobs(cases: list[Case], done=frozenset()) -> list[tuple[Case, str]]:
    """(case, kind) of every episode the suite runs, pure RL and RGB, less those whose run_key is in done (the
    episodes a resumed suite already has)."""
    return [(case, kind) for case in cases for kind in KINDS if run_key(case, kind) not in done]


def single_episode_jobs(cases: list[Case], planner_config, backend: str = "mujoco", robustness=None,
                        done=frozenset(), loop: LoopConfig = SYNC) -> list[EpisodeJob]:
    """The suite's episodes (``episode_jobs``) as jobs of the episodes engine."""
    return [EpisodeJob(case, kind, planner_config, backend, robustness, loop)
            for case, kind in episode_jobs(cases, done)]


def run_suite(cases: list[Case], planner_config, backend: str = "mujoco", workers: int = 1, progress=None,
              engine: str = "episodes", batch_size: int = 64, robustness=None, done=frozenset(),
              loop: LoopConfig = SYNC, deadline: float | None = None, concurrent: int = 1) -> list:
    """Every case with pure RL and with RGB (less the episodes in ``done``, see episode_jobs); returns the
    metrics of the episodes run. engine 'batched': the cases that can share a batch (prior, duration, cost
    structure) run batch_size at a time (rgb_warp.batched), ``concurrent`` batches at once
    (rgb_warp.batched.concurrent). ``loop``: sync mode, e.g. with a plan_delay (episodes engine only).
    ``deadline`` (time.perf_counter's clock): no batch (or group of concurrent batches) or episode starts after it
    but the first (one at a time only: a time-limited job stops between them, complete_cases says what is
    done)."""
    if engine not in ENGINES:
        raise ValueError(f"unknown suite engine {engine!r}; choose from {ENGINES}")
    check_suite_loop(loop, engine)
    if deadline is not None and workers > 1:
        raise ValueError("a deadline stops a suite between episodes run one at a time, not in worker processes")
    if concurrent > 1 and engine != "batched":
        raise ValueError(f"concurrent batches ({concurrent}) need the batched engine, got engine {engine!r}")
    if engine == "batched":
        if workers > 1:
            raise ValueError("workers run single episodes in processes; the batched engine runs one batch at a time")
        return run_suite_batched(cases, planner_config, backend, batch_size, progress, robustness, done, deadline,
                                 concurrent)
    jobs = single_episode_jobs(cases, planner_config, backend, robustness, done, loop)
    if workers <= 1:
        results = []
        for job in jobs:
            if results and _past(deadline):
                break
            results.append(job.run())
            if progress:
                progress(len(results), len(jobs), results[-1])
        return results
    import multiprocessing as mp

    cores = max(1, len(os.sched_getaffinity(0)) // workers)
    context = mp.get_context("spawn")
    with context.Pool(workers, initializer=_worker_init, initargs=(cores, context.Value("i", 0))) as pool:
        results = []
        for result in pool.imap(EpisodeJob.run, jobs):
            results.append(result)
            if progress:
                progress(len(results), len(jobs), result)
    return results


def batches(cases: list[Case], batch_size: int, done=frozenset()) -> list[tuple[str, list[Case]]]:
    """(kind, cases) groups that can run as one batch each: same prior, duration and cost structure; pure RL's
    first; within a group the hardest-pushed first (a batch forecasts while any of its episodes recovers from a
    push, rgb_warp.foresight: the hard pushes together leave the others' batches without). Episodes in ``done``
    are left out (episode_jobs)."""
    from rgb_warp.batched.runner import cost_signature

    groups: dict[tuple, list[Case]] = {}
    jobs = episode_jobs(cases, done)
    for kind in KINDS:
        for case in (case for case, k in jobs if k == kind):
            key = (kind, case.prior, case.task.duration, cost_signature(case.task) if kind == "rgb" else ())
            groups.setdefault(key, []).append(case)
    hardest_push = lambda case: -max((push.impulse_ns for push in case.task.pushes), default=0.0)
    groups = {key: sorted(group, key=hardest_push) for key, group in groups.items()}  # stable: grid order within
    return [(key[0], group[i:i + batch_size]) for key, group in groups.items()
            for i in range(0, len(group), batch_size)]


def batch_jobs(cases: list[Case], planner_config, backend: str = "mujoco", batch_size: int = 64, robustness=None,
               done=frozenset()) -> list[BatchJob]:
    """The suite's batches (``batches``) as jobs."""
    return [BatchJob(kind, tuple(group), planner_config, backend, robustness)
            for kind, group in batches(cases, batch_size, done)]


def run_suite_batched(cases: list[Case], planner_config, backend: str = "mujoco", batch_size: int = 64,
                      progress=None, robustness=None, done=frozenset(), deadline: float | None = None,
                      concurrent: int = 1) -> list:
    """The suite's episodes in batches (rgb_warp.batched.run_batch), ``concurrent`` consecutive batches at once
    (rgb_warp.batched.run_concurrently); ``deadline``: see run_suite."""
    from rgb_warp.batched.concurrent import run_concurrently

    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    if concurrent < 1:
        raise ValueError(f"concurrent must be >= 1, got {concurrent}")
    jobs = batch_jobs(cases, planner_config, backend, batch_size, robustness, done)
    total, results = sum(len(job.cases) for job in jobs), []
    for k in range(0, len(jobs), concurrent):
        if k > 0 and _past(deadline):
            break
        group = jobs[k:k + concurrent]
        for job, batch_results in zip(group, run_concurrently([job.prepare() for job in group])):
            for record in job.records(batch_results):
                results.append(record)
                if progress:
                    progress(len(results), total, record)
    return results


def tracking_key(task: Task) -> str | None:
    """The metric a cell's verdict reads: the task's first tracking metric (None: no cost, nothing to track)."""
    return task.tracking[0] if task.tracking and task.costs else None


def other_metrics(task: Task) -> tuple[str, ...]:
    """The task's further tracking metrics: shown beside the verdict's (a trade-off shows), not part of it."""
    return tuple(task.tracking[1:]) if task.costs else ()


def _past(deadline: float | None) -> bool:
    return deadline is not None and time.perf_counter() >= deadline


def complete_cases(cases: list[Case], runs: list[dict]) -> list[Case]:
    """The cases of the cells whose every episode (each seed, RL and RGB) is in ``runs``: what a suite stopped
    early can report."""
    have = {record_key(r) for r in runs}
    missing = {case.cell for case in cases for kind in KINDS if run_key(case, kind) not in have}
    return [case for case in cases if case.cell not in missing]


def verdicts(cases: list[Case], runs: list[dict]) -> list[dict]:
    """Per cell: survival of RL and RGB, the tracking metric's mean over surviving episodes, and whether it holds;
    the task's other tracking metrics' means beside it (``rl_others``, ``rgb_others``)."""
    cells: dict[tuple, dict] = {}
    by_key = {record_key(r): r for r in runs}
    for case in cases:
        cell = cells.setdefault(case.cell, {"prior": case.prior, "task": case.task.name, "push": case.push,
                                            "metric": tracking_key(case.task), "others": other_metrics(case.task),
                                            "rl": [], "rgb": []})
        for kind in KINDS:
            cell[kind].append(by_key[run_key(case, kind)])
    rows = []
    for cell in cells.values():
        row = {k: cell[k] for k in ("prior", "task", "push", "metric")}
        for kind in ("rl", "rgb"):
            episodes = cell[kind]
            alive = [e for e in episodes if not e["fell"]]
            row[f"{kind}_survived"], row["episodes"] = len(alive), len(episodes)
            values = [e[cell["metric"]] for e in alive] if cell["metric"] else []
            row[f"{kind}_tracking"] = float(np.mean(values)) if values else math.nan
            row[f"{kind}_others"] = {m: float(np.mean([e.get(m, math.nan) for e in alive])) if alive else math.nan
                                     for m in cell["others"]}  # (a metric older runs' records lack: nan)
            # how much the executed targets move per 20 ms (metrics.target_step_rms; nan in older runs' records)
            steps = [e.get("target_step_rms", math.nan) for e in alive]
            row[f"{kind}_target_step"] = float(np.mean(steps)) if steps else math.nan
        survives = row["rgb_survived"] >= row["rl_survived"]
        row["survival_p"] = fewer_survive_p(row["rgb_survived"], row["rl_survived"], row["episodes"])
        tracks = row["metric"] is None or not (row["rgb_tracking"] >= row["rl_tracking"])  # nan (none alive): moot
        row["holds"] = bool(survives and tracks)
        rows.append(row)
    return rows


def fewer_survive_p(rgb: int, rl: int, n: int) -> float:
    """One-sided Fisher exact test, n episodes each: the chance that RGB survives ``rgb`` times or fewer if both
    controllers survived alike (the rgb + rl survivors dealt at random among the 2n episodes)."""
    total = rgb + rl
    return sum(math.comb(n, x) * math.comb(n, total - x) for x in range(rgb + 1)) / math.comb(2 * n, total)


def survival_summary(rows: list[dict], unit: str = "cells") -> str:
    fewer = [r for r in rows if r["rgb_survived"] < r["rl_survived"]]
    return (f"RGB survives less often than RL in {len(fewer)} {unit} "
            f"({sum(r['survival_p'] < 0.05 for r in fewer)} of them with p < 0.05)")


def _fewer_p_text(row: dict) -> str:
    """The table's p (fewer) column: the p-value where RGB survives less often than RL, else empty."""
    return f"{row['survival_p']:.2g}" if row["rgb_survived"] < row["rl_survived"] else ""


PHASE_IN_LABEL = re.compile(r" @ phase \S+")


def over_the_stride(rows: list[dict]) -> list[dict]:
    """The cells pushed at a gait phase, pooled over the phases per prior, task and push ("forward 40 N s after
    3 s"): survival of RL and RGB over the whole stride, with the Fisher p of RGB surviving less often. A weakness
    at one phase beside a strength at another is a shift of where in the stride a push fells; RGB surviving less
    often over all of them is a weakness of its own. Only pushes with more than one phase in the rows."""
    groups: dict[tuple, dict] = {}
    for r in rows:
        if not PHASE_IN_LABEL.search(r["push"]):
            continue
        push = PHASE_IN_LABEL.sub("", r["push"])
        g = groups.setdefault((r["prior"], r["task"], push), {"prior": r["prior"], "task": r["task"], "push": push,
                                                              "phases": 0, "episodes": 0, "rl_survived": 0,
                                                              "rgb_survived": 0})
        g["phases"] += 1
        for key in ("episodes", "rl_survived", "rgb_survived"):
            g[key] += r[key]
    pooled = [g for g in groups.values() if g["phases"] > 1]
    for g in pooled:
        g["survival_p"] = fewer_survive_p(g["rgb_survived"], g["rl_survived"], g["episodes"])
    return pooled


def stride_table(pooled: list[dict]) -> str:
    lines = ["| prior | task | push, all phases | phases | survived RL | survived RGB | p (fewer) |",
             "|---|---|---|---|---|---|---|"]
    for g in pooled:
        n = g["episodes"]
        lines.append(f"| {g['prior']} | {g['task']} | {g['push']} | {g['phases']} | {g['rl_survived']}/{n} | "
                     f"{g['rgb_survived']}/{n} | {_fewer_p_text(g)} |")
    return "\n".join(lines)


def markdown_table(rows: list[dict]) -> str:
    lines = ["| prior | task | push | survived RL | survived RGB | p (fewer) | metric | RL | RGB | holds "
             "| other metrics, RL / RGB | target step RL | target step RGB |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        n = r["episodes"]
        rl_others, rgb_others = r.get("rl_others", {}), r.get("rgb_others", {})  # older runs' rows: none
        others = "; ".join(f"{m} {rl_others[m]:.4g} / {rgb_others[m]:.4g}" for m in rl_others) or "-"
        lines.append(f"| {r['prior']} | {r['task']} | {r['push']} | {r['rl_survived']}/{n} | {r['rgb_survived']}/{n}"
                     f" | {_fewer_p_text(r)} | {r['metric'] or '-'} | {r['rl_tracking']:.4g} | "
                     f"{r['rgb_tracking']:.4g} | {'yes' if r['holds'] else '**no**'} | {others} | "
                     f"{r['rl_target_step']:.3f} | {r['rgb_target_step']:.3f} |")
    return "\n".join(lines)


def heat_map(rows: list[dict], path) -> None:
    """Survival of RL and RGB per cell, and RGB's tracking relative to RL's (log scale; < 1 is better)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [f"{r['prior']} | {r['task']} | {r['push']}" for r in rows]
    survival = np.array([[r["rl_survived"] / r["episodes"], r["rgb_survived"] / r["episodes"]] for r in rows])
    ratio = np.array([[r["rgb_tracking"] / r["rl_tracking"] if r["metric"] else np.nan] for r in rows])
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 0.35 * len(rows) + 1.5), width_ratios=[2, 1], sharey=True)
    im = a.imshow(survival, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    a.set_xticks([0, 1], ["RL survival", "RGB survival"])
    a.set_yticks(range(len(rows)), labels, fontsize=7)
    for (i, j), v in np.ndenumerate(survival):
        a.text(j, i, f"{v:.0%}", ha="center", va="center", fontsize=7)
    fig.colorbar(im, ax=a, fraction=0.05)
    im2 = b.imshow(np.log10(ratio), cmap="RdYlGn_r", vmin=-1.5, vmax=1.5, aspect="auto")
    b.set_xticks([0], ["RGB / RL tracking"])
    for (i, j), v in np.ndenumerate(ratio):
        if np.isfinite(v):
            b.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=7)
    fig.colorbar(im2, ax=b, fraction=0.1, label="log10 ratio")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
