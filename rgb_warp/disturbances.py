"""Pushes on the world's robot (the planner is not told): a force on a body for a while, via xfrc_applied."""
from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from rgb_warp.geometry import yaw_of

DIRECTIONS = {"forward": (1.0, 0.0), "backward": (-1.0, 0.0), "left": (0.0, 1.0), "right": (0.0, -1.0)}


@dataclass(frozen=True)
class Push:
    """A constant force [N] on ``body`` from ``time`` for ``duration`` s (impulse = force x duration).

    ``force`` is (forward, left, up) in the robot's heading frame at the push's onset (so "left" is left of the
    way the robot faces). ``phase``: if set (in [0, 1)), the push starts at the first policy step at or after
    ``time`` where the gait clock's left-foot phase is ``phase`` of its period (the clock of a walk from t = 0).
    """

    time: float
    duration: float
    force: tuple[float, float, float]
    body: str = "pelvis"
    phase: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "force", tuple(float(f) for f in self.force))
        if not (math.isfinite(self.time) and self.time >= 0):
            raise ValueError(f"push time must be >= 0 s, got {self.time}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"push duration must be > 0 s, got {self.duration}")
        if len(self.force) != 3 or not all(math.isfinite(f) for f in self.force):
            raise ValueError(f"push force must be three finite numbers (forward, left, up) [N], got {self.force}")
        if self.phase is not None and not 0.0 <= self.phase < 1.0:
            raise ValueError(f"push phase must be in [0, 1), got {self.phase}")

    @classmethod
    def impulse(cls, time: float, impulse: float, direction: str, duration: float = 0.1, **kw) -> Push:
        """A push of ``impulse`` [N s] towards ``direction`` (forward/backward/left/right) spread over ``duration``."""
        if direction not in DIRECTIONS:
            raise ValueError(f"push direction must be one of {sorted(DIRECTIONS)}, got {direction!r}")
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"push duration must be > 0 s, got {duration}")
        fx, fy = DIRECTIONS[direction]
        f = impulse / duration
        return cls(time, duration, (f * fx, f * fy, 0.0), **kw)

    @property
    def impulse_ns(self) -> float:
        return float(np.linalg.norm(self.force)) * self.duration

    def start_time(self, policy_dt: float, gait_period: float) -> float:
        if self.phase is None:
            return self.time
        k = math.ceil(self.time / policy_dt - 1e-9)
        steps_per_period = round(gait_period / policy_dt)
        # the clock's left phase after policy step k is (k + 1) / steps_per_period of a period
        target = round(self.phase * steps_per_period)
        k += (target - (k + 1)) % steps_per_period
        return k * policy_dt


class PushSchedule:
    """The world's pushes of one episode: sets ``data.xfrc_applied`` before each physics step."""

    def __init__(self, model: mujoco.MjModel, pushes, policy_dt: float, gait_period: float):
        self.pushes = list(pushes)
        self.bodies = []  # body id of each push
        for p in self.pushes:
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, p.body)
            if body < 0:
                raise ValueError(f"push on unknown body {p.body!r}")
            self.bodies.append(body)
        self.starts = [p.start_time(policy_dt, gait_period) for p in self.pushes]  # onset of each push [s]
        self._world_force: list[np.ndarray | None] = [None] * len(self.pushes)

    def apply(self, data: mujoco.MjData) -> None:
        if not self.pushes:
            return
        data.xfrc_applied[:] = 0.0
        t = data.time + 1e-9
        for k, (push, body, start) in enumerate(zip(self.pushes, self.bodies, self.starts)):
            if not start <= t < start + push.duration:
                continue
            if self._world_force[k] is None:  # heading frame at the onset
                yaw = float(yaw_of(data.qpos[3:7]))
                c, s = math.cos(yaw), math.sin(yaw)
                fx, fy, fz = push.force
                self._world_force[k] = np.array([c * fx - s * fy, s * fx + c * fy, fz])
            data.xfrc_applied[body, :3] += self._world_force[k]
