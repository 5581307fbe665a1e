"""Tasks as data: the prior's command (or schedule), cost terms with their references, pushes, the metrics that
say how well the task went, the plot, and the paper's reported figures where it has any.

A new task is one entry in TASKS (or a Task built in user code and passed to the runner).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from rgb_warp.costs import TaskCost
from rgb_warp.disturbances import Push
from rgb_warp.schedules import CommandSchedule, PiecewiseLinear

PLOTS = ("walk", "height")
TRACKING_METRICS = ("lateral_rmse", "heading_rmse_deg", "height_rmse", "vx_rmse", "vy_rmse")


@dataclass(frozen=True)
class Task:
    name: str
    duration: float  # seconds of simulated time
    command: CommandSchedule  # (vx, vy, wz) over time: a tuple is a constant command
    costs: dict = field(default_factory=dict)  # TaskCost.from_spec: name -> weight or {"weight": w, ...params}
    pushes: tuple[Push, ...] = ()
    tracking: tuple[str, ...] = ()  # metric keys that measure the task (lower is better), for tables and the suite
    plot: str = "walk"
    paper: dict = field(default_factory=dict)  # controller -> metric -> the paper's figure

    def __post_init__(self):
        if not isinstance(self.command, CommandSchedule):
            object.__setattr__(self, "command", CommandSchedule.constant(self.command))
        object.__setattr__(self, "pushes", tuple(self.pushes))
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"task {self.name!r}: duration must be > 0 s, got {self.duration}")
        if self.plot not in PLOTS:
            raise ValueError(f"task {self.name!r}: plot must be one of {PLOTS}, got {self.plot!r}")
        unknown = [k for k in self.tracking if k not in TRACKING_METRICS]
        if unknown or ("height_rmse" in self.tracking and "base_height" not in self.costs):
            raise ValueError(f"task {self.name!r}: tracking metrics {list(self.tracking)}: choose from "
                             f"{TRACKING_METRICS} (height_rmse needs a base_height cost)")
        if not all(isinstance(p, Push) for p in self.pushes):
            raise ValueError(f"task {self.name!r}: pushes must be Push objects, got {self.pushes}")
        self.cost()  # unknown terms or parameters, missing required ones: refused here

    def cost(self) -> TaskCost:
        return TaskCost.from_spec(self.costs)

    def param(self, term: str, name: str, default=None):
        """A cost term's parameter (a number or a PiecewiseLinear), or ``default`` if the task does not set it."""
        spec = self.costs.get(term)
        return spec.get(name, default) if isinstance(spec, dict) else default

    def with_param(self, term: str, name: str, value) -> Task:
        """A copy with one cost parameter set (validated)."""
        if term not in self.costs:
            raise ValueError(f"task {self.name!r} has no cost term {term!r}; it has {sorted(self.costs)}")
        spec = self.costs[term]
        spec = dict(spec) if isinstance(spec, dict) else {"weight": spec}
        task = replace(self, costs={**self.costs, term: {**spec, name: value}})
        heading = task.costs.get("heading")
        if (term, name) == ("lateral_position", "y_des") and isinstance(heading, dict) and heading.get("lookahead"):
            return task.with_param("heading", "y_line", value)  # the line guidance follows the lateral reference
        return task

    def with_(self, **changes) -> Task:
        return replace(self, **changes)


def reference_at(value, t: np.ndarray, default) -> np.ndarray:
    """A parameter (number, PiecewiseLinear or None -> default) evaluated at times t."""
    value = default if value is None else value
    return np.asarray(value(t) if callable(value) else np.full(len(t), float(value)), dtype=float)


# Squat (paper Fig. 4: piecewise-linear, 0.71-0.78 m). The RL prior stands at ~0.765 m. Schedule:
# 0-1 s hold 0.76, 1-3 s descend to 0.71, 3-4.5 s hold, 4.5-6.5 s rise to 0.78, 6.5-7.5 s hold, 7.5-8 s back to 0.76.
SQUAT_REFERENCE = PiecewiseLinear(
    times=(0.0, 1.0, 3.0, 4.5, 6.5, 7.5, 8.0), values=(0.76, 0.76, 0.71, 0.71, 0.78, 0.78, 0.76)
)
# the paper's straight-walk objective: 25 (y - y_start)^2 + 25 wrap(yaw - 0)^2 (standing keeps it as it is)
STAND_COSTS = {"lateral_position": 25.0, "heading": 25.0}
# Walking, more than 0.2 m off the line the heading reference points back to it (line-of-sight guidance,
# costs.heading): after a push a 0.02 s horizon cannot see that heading back is what returns the walker to its
# line, and the plain heading cost holds it parallel to the line instead. Within the deadband: the paper's cost.
LINE_GUIDANCE = {"lookahead": 0.5, "deadband": 0.2, "max_angle": 0.3}
WALK_COSTS = {"lateral_position": 25.0, "heading": {"weight": 25.0, **LINE_GUIDANCE}}
WALK_TRACKING = ("lateral_rmse", "heading_rmse_deg")


def lane_change(offset: float, at: float = 1.0, over: float = 1.0, duration: float = 6.0) -> Task:
    """Walk at 1 m/s and move the lateral reference by ``offset`` m between ``at`` and ``at + over`` s."""
    y_des = PiecewiseLinear((0.0, at, at + over), (0.0, 0.0, offset))
    return Task(f"lane_change_{offset:+.2f}", duration, (1.0, 0.0, 0.0),
                {"lateral_position": {"weight": 25.0, "y_des": y_des},
                 "heading": {"weight": 25.0, **LINE_GUIDANCE, "y_line": y_des}}, tracking=WALK_TRACKING)


def turn(rate: float = 0.5, start: float = 1.0, stop: float = 4.0, duration: float = 6.0, speed: float = 0.5) -> Task:
    """Walk at ``speed`` and turn at ``rate`` rad/s from ``start`` to ``stop`` s; the heading reference follows."""
    command = CommandSchedule((0.0, start, stop), ((speed, 0.0, 0.0), (speed, 0.0, rate), (speed, 0.0, 0.0)))
    yaw_des = PiecewiseLinear((0.0, start, stop), (0.0, 0.0, rate * (stop - start)))
    return Task(f"turn_{rate:+.2f}", duration, command, {"heading": {"weight": 25.0, "yaw_des": yaw_des}},
                tracking=("heading_rmse_deg",))


PAPER_UPDATE_RATE_HZ = 280.0  # the paper's average planner update rate (24-core CPU, async)

TASKS = {
    "straight_walk": Task(
        "straight_walk", 11.265, (1.0, 0.0, 0.0), WALK_COSTS, tracking=WALK_TRACKING,
        paper={"rl": {"lateral_rmse": 0.339, "vx_rmse": 0.806, "vy_rmse": 0.046},
               "rgb": {"lateral_rmse": 0.022, "vx_rmse": 0.773, "vy_rmse": 0.021,
                       "update_rate_hz_mean": PAPER_UPDATE_RATE_HZ}},
    ),
    "squat": Task(
        "squat", 8.0, (0.0, 0.0, 0.0), {"base_height": {"weight": 100.0, "z_des": SQUAT_REFERENCE}},
        tracking=("height_rmse",), plot="height",
    ),
    "slow_walk": Task("slow_walk", 6.0, (0.5, 0.0, 0.0), WALK_COSTS, tracking=WALK_TRACKING),
    # the straight walk that also asks for the commanded speed (the priors walk ~0.7 m/s at 1 m/s), with a fall
    # penalty at the horizon's end: for long horizons (the prior in the loop)
    "fast_walk": Task("fast_walk", 11.265, (1.0, 0.0, 0.0),
                      {**WALK_COSTS, "velocity_tracking": 10.0, "fall": {"weight": 100.0, "terminal": True}},
                      tracking=("lateral_rmse", "vx_rmse")),
    "stand": Task("stand", 6.0, (0.0, 0.0, 0.0), STAND_COSTS, tracking=WALK_TRACKING),
    "lane_change": lane_change(0.3).with_(name="lane_change"),
    "turn": turn().with_(name="turn"),
}
PAPER_TASKS = ("straight_walk", "squat")


def get_task(name: str) -> Task:
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; choose from {sorted(TASKS)}")
    return TASKS[name]
