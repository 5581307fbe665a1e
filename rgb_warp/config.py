"""One configuration tree for a run: task, controller, planner (MPPIConfig), planner model, backend, loop, output.

The command line is generated from these dataclasses (rgb_warp.options); every "auto" is resolved in one
place, ``resolve``, before anything is built.
"""
from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import torch

from rgb_warp.controllers.sync import REPLAN_RATE, check_plan_delay
from rgb_warp.disturbances import Push
from rgb_warp.mppi import MPPIConfig
from rgb_warp.options import nonnegative, option, positive
from rgb_warp.robot import FAST_TIMESTEP, INTEGRATORS, JACOBIANS, PlannerModelOptions
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.schedules import PiecewiseLinear
from rgb_warp.tasks import PAPER_TASKS, TASKS, Task, get_task

BACKENDS = ("auto", "mujoco", "warp")
MODES = ("auto", "sync", "async")
PLANNER_MODELS = ("auto", "full", "lean", "fast")
CONTROLLERS = ("rl", "rgb", "both")


def _threads(text: str):
    return text if text == "auto" else positive(int)(text)


def _command(text: str) -> tuple[float, float, float]:
    parts = [float(p) for p in text.split(",")]
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"a command is vx,vy,wz (three numbers), got {text!r}")
    return tuple(parts)


@dataclass(frozen=True)
class PlannerModelConfig:
    preset: str = option("auto", flags=("--planner-model",), choices=PLANNER_MODELS,
                         help="the planner's model (the world is always the full model). full: the world's physics;"
                              " lean: no frictionloss/tendon limits, 3 foot capsules, Newton 4 it.; fast: lean with"
                              " only the foot-floor contact pairs, dt 0.005; auto: fast")
    dt: float | None = option(None, flags=("--planner-dt",), parse=positive(float),
                              help="rollout timestep [s] (None: the preset's)")
    integrator: str | None = option(None, flags=("--planner-integrator",), choices=sorted(INTEGRATORS))
    jacobian: str | None = option(None, flags=("--planner-jacobian",), choices=sorted(JACOBIANS))

    def __post_init__(self):
        if self.preset not in PLANNER_MODELS:
            raise ValueError(f"unknown planner model {self.preset!r}; choose from {PLANNER_MODELS}")

    def options(self) -> PlannerModelOptions:
        """'auto' is 'fast' (it tracks better than 'full' on both backends, at a third of the GPU latency:
        docs/measurements/history.md, "Task quality of the planner models")."""
        preset = "fast" if self.preset == "auto" else self.preset
        if preset == "full":
            options = PlannerModelOptions(timestep=self.dt)
        elif preset == "lean":
            options = PlannerModelOptions.lean(self.dt)
        else:
            options = PlannerModelOptions.fast(self.dt or FAST_TIMESTEP)
        overrides = {"integrator": self.integrator, "jacobian": self.jacobian}
        return replace(options, **{k: v for k, v in overrides.items() if v is not None})


@dataclass(frozen=True)
class LoopConfig:
    mode: str = option("auto", choices=MODES,
                       help="sync: planner every 1/replan-rate s of simulated time while the world waits "
                            "(deterministic); async: real-time world, planners in their own threads (the paper's "
                            "setting); auto: async with the warp backend on a GPU, else sync")
    replan_rate: float = option(REPLAN_RATE, parse=positive(float), help="sync mode: plans per simulated s")
    planner_threads: int | str = option("auto", parse=_threads,
                                        help="async mode: planners in their own threads (and CUDA streams); sync "
                                             "mode with --plan-delay: plans on their way at once; auto: 2 for the "
                                             "Warp backend on a GPU in async mode, else 1")
    warm_start: bool = option(True, help="start a plan from the previous one while the prior's target holds")
    plan_delay: float = option(0.0, parse=float,
                               help="sync mode, episodes engine: a plan takes effect this many simulated s after "
                                    "the state it starts from, and the next starts once one of --planner-threads "
                                    "took effect (async planners' latency, simulated deterministically); 0: at once")
    delay_compensation: bool | None = option(None, boolean=True,
                                             help="a delayed plan (async, or --plan-delay) starts from the world's "
                                                  "state predicted for when it takes effect (rgb_warp.prediction); "
                                                  "default: on, but not with --prior-in-loop")
    engine: str = option("auto", choices=("auto", "episodes", "batched"),
                         help="sync mode: batched steps all seeds of a run together (rgb_warp.batched; not with "
                              "--prior-in-loop); episodes: one after another; auto: batched with warp on a GPU")

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"unknown loop mode {self.mode!r}; choose from {MODES}")
        if not (self.replan_rate > 0 and math.isfinite(self.replan_rate)):
            raise ValueError(f"replan_rate must be > 0 Hz, got {self.replan_rate}")
        if self.planner_threads != "auto" and (not isinstance(self.planner_threads, int) or self.planner_threads < 1):
            raise ValueError(f"planner_threads must be 'auto' or >= 1, got {self.planner_threads!r}")
        if self.engine not in ("auto", "episodes", "batched"):
            raise ValueError(f"unknown engine {self.engine!r}; choose auto, episodes or batched")
        if self.mode == "async" and self.engine == "batched":
            raise ValueError("the batched engine is synchronous: use --mode sync (or --engine episodes)")
        check_plan_delay(self.plan_delay)
        if self.plan_delay > 0 and self.mode == "async":
            raise ValueError("plan_delay simulates a planner's delay in sync mode; an async planner has its own")
        if self.plan_delay > 0 and self.engine == "batched":
            raise ValueError("the batched engine does not simulate a plan delay: use --engine episodes")
        if self.delay_compensation not in (None, True, False):
            raise ValueError(f"delay_compensation must be None (auto), True or False, got {self.delay_compensation!r}")
        if self.mode == "sync" and self.planner_threads not in ("auto", 1) and self.plan_delay == 0:
            raise ValueError(f"planner_threads {self.planner_threads} needs async mode (mode is sync), or in sync "
                             f"mode a plan_delay (planners whose plans are on their way at once)")


@dataclass(frozen=True)
class TaskConfig:
    name: str = option("all", flags=("--experiment", "--task"), choices=sorted(TASKS) + ["all"],
                       help="all: the paper's two (straight_walk, squat)")
    command: tuple | None = option(None, parse=_command, help="vx,vy,wz: a constant command instead of the task's")
    pushes: tuple = option((), flags=("--push",), nargs="+",
                           help="pushes on the pelvis, each 't=3.0,impulse=30,dir=left[,duration=0.1][,phase=0.25]'"
                                " (impulse in N s; dir forward/backward/left/right in the heading frame)")
    cost_params: tuple = option((), flags=("--cost-param",), nargs="+",
                                help="override a cost parameter: 'term.param=value', value a number, 'none' or a "
                                     "reference 't0:v0,t1:v1,...' (e.g. lateral_position.y_des=0:0,2:0.3; "
                                     "heading.lookahead=none: the paper's heading cost)")
    duration: float | None = option(None, parse=positive(float), help="override the task's duration [s]")
    joint_noise: float = option(0.02, parse=nonnegative, help="start joint perturbation, +-rad (0: none)")

    def __post_init__(self):
        if not (self.joint_noise >= 0 and math.isfinite(self.joint_noise)):
            raise ValueError(f"joint_noise must be >= 0, got {self.joint_noise}")

    def names(self) -> list[str]:
        return list(PAPER_TASKS) if self.name == "all" else [self.name]

    def build(self, name: str) -> Task:
        """The named task with this config's overrides applied (each validated)."""
        task = get_task(name)
        if self.command is not None:
            task = task.with_(command=tuple(self.command))
        if self.duration is not None:
            task = task.with_(duration=self.duration)
        if self.pushes:
            task = task.with_(pushes=task.pushes + tuple(parse_push(p) for p in self.pushes))
        for text in self.cost_params:
            term, param, value = parse_cost_param(text)
            task = task.with_param(term, param, value)
        return task


def parse_push(text: str) -> Push:
    """'t=3.0,impulse=30,dir=left[,duration=0.1][,phase=0.25]' -> Push."""
    try:
        fields = dict(item.split("=", 1) for item in text.split(","))
    except ValueError:
        raise ValueError(f"push {text!r}: expected key=value pairs separated by commas") from None
    unknown = set(fields) - {"t", "impulse", "dir", "duration", "phase"}
    missing = {"t", "impulse", "dir"} - set(fields)
    if unknown or missing:
        raise ValueError(f"push {text!r}: unknown keys {sorted(unknown)}, missing keys {sorted(missing)} "
                         f"(keys: t, impulse, dir, duration, phase)")
    phase = float(fields["phase"]) if "phase" in fields else None
    return Push.impulse(float(fields["t"]), float(fields["impulse"]), fields["dir"],
                        float(fields.get("duration", 0.1)), phase=phase)


def parse_cost_param(text: str):
    """'term.param=value' with value a number, none, true/false or 't0:v0,t1:v1,...' (a PiecewiseLinear
    reference)."""
    try:
        key, value = text.split("=", 1)
        term, param = key.split(".", 1)
        if ":" in value:
            pairs = [p.split(":") for p in value.split(",")]
            return term, param, PiecewiseLinear(tuple(float(t) for t, _ in pairs), tuple(float(v) for _, v in pairs))
        words = {"none": None, "true": True, "false": False}
        return term, param, words[value.lower()] if value.lower() in words else float(value)
    except ValueError as exc:
        raise ValueError(f"cost parameter {text!r}: expected term.param=number (or none, true, false) or "
                         f"term.param=t0:v0,t1:v1 ({exc})") from None


@dataclass(frozen=True)
class OutputConfig:
    out: Path | None = option(None, parse=Path, help="output folder (default results/<date-time>)")
    json: Path | None = option(None, parse=Path, help="also write the metrics JSON here")
    plots: bool = option(True, help="PNG plots of the first seed")
    video: bool = option(False, help="MP4 per episode of the first seed (offscreen, meshes)")
    viewer: bool = option(False, help="replay each episode in MuJoCo's viewer (needs a display)")
    progress: bool | None = option(None, boolean=True, help="progress bar per episode (None: when on a terminal)")


@dataclass(frozen=True)
class RunConfig:
    task: TaskConfig = field(default_factory=TaskConfig)
    controller: str = option("both", choices=CONTROLLERS)
    policy: str = option("fastsac", help="'fastsac', 'ppo' or a path to an ONNX policy")
    seeds: tuple = option((0,), flags=("--seed", "--seeds"), parse=int, nargs="+",
                          help="one or more seeds (start perturbation, planner noise)")
    backend: str = option("auto", choices=BACKENDS, help="auto: warp on a CUDA GPU, else mujoco")
    planner: MPPIConfig = field(default_factory=MPPIConfig)
    model: PlannerModelConfig = field(default_factory=PlannerModelConfig)
    loop: LoopConfig = field(default_factory=LoopConfig)
    robustness: RobustnessConfig = field(default_factory=RobustnessConfig)
    output: OutputConfig = field(default_factory=OutputConfig)

    def __post_init__(self):
        if self.controller not in CONTROLLERS:
            raise ValueError(f"unknown controller {self.controller!r}; choose from {CONTROLLERS}")
        if self.backend not in BACKENDS:
            raise ValueError(f"unknown backend {self.backend!r}; choose from {BACKENDS}")
        object.__setattr__(self, "seeds", tuple(self.seeds))

    def controllers(self) -> list[str]:
        return ["rl", "rgb"] if self.controller == "both" else [self.controller]


def resolve_backend(name: str) -> str:
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; choose from {BACKENDS}")
    if name == "auto":
        return "warp" if torch.cuda.is_available() else "mujoco"
    return name


def resolve_loop(loop: LoopConfig, backend: str) -> LoopConfig:
    """mode auto: async with Warp on a GPU (the paper's setting), else sync (deterministic). threads auto: two
    planners where they pay (an H100: one fast planner 250 Hz, two 450 Hz), else one (on a CPU the physics
    already uses every core)."""
    warp_on_gpu = backend == "warp" and torch.cuda.is_available()
    mode = loop.mode if loop.mode != "auto" else (
        "async" if warp_on_gpu and loop.engine != "batched" and loop.plan_delay == 0 else "sync")
    threads = loop.planner_threads
    if threads == "auto":
        threads = 2 if mode == "async" and warp_on_gpu else 1
    engine = loop.engine if loop.engine != "auto" else (
        "batched" if mode == "sync" and warp_on_gpu and loop.plan_delay == 0 else "episodes")
    return replace(loop, mode=mode, planner_threads=threads, engine=engine)


def resolve(run: RunConfig) -> RunConfig:
    """Every 'auto' replaced by what it means on this machine."""
    backend = resolve_backend(run.backend)
    model = replace(run.model, preset="fast") if run.model.preset == "auto" else run.model
    loop = resolve_loop(run.loop, backend)
    if loop.engine == "batched" and run.planner.prior_in_loop:
        if run.loop.engine == "batched":
            raise ValueError("the batched engine does not run the prior-in-the-loop mode: use --engine episodes")
        loop = replace(loop, engine="episodes")
    run.robustness.recovery.foresight_seconds(loop.mode, run.planner.prior_in_loop)  # refused before anything runs
    return replace(run, backend=backend, loop=loop, model=model)
