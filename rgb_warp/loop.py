"""Closed loop in plain MuJoCo: physics at 500 Hz, controller asked for joint targets every physics step."""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from rgb_warp.disturbances import Push, PushSchedule
from rgb_warp.prior import GAIT_PERIOD, POLICY_DT
from rgb_warp.robot import standing_state

FALL_HEIGHT = 0.45  # pelvis below this: the robot fell


class Controller(Protocol):
    """reset at the episode's start, act every physics step; an optional end_episode() is called at its end."""

    def reset(self, data: mujoco.MjData) -> None: ...
    def act(self, data: mujoco.MjData) -> np.ndarray: ...


@dataclass
class Trajectory:
    """Time series sampled at every physics step (before it)."""

    time: np.ndarray  # [S]
    qpos: np.ndarray  # [S, nq] full state, for rendering and replay
    base_pos: np.ndarray  # [S, 3] world
    base_quat: np.ndarray  # [S, 4] wxyz
    base_lin_vel: np.ndarray  # [S, 3] world
    q_des: np.ndarray  # [S, J]
    fell: bool
    fall_time: float | None
    wall_time: float = float("nan")
    real_time_factor: float = float("nan")  # simulated seconds per wall second
    act_time: np.ndarray | None = None  # [S] wall seconds of each controller.act call (policy, plan lookup)
    max_lag: float = 0.0  # real-time loop: the most the world fell behind the wall clock [s]


def perturbed_start(model: mujoco.MjModel, seed: int, joint_noise: float) -> mujoco.MjData:
    """Standing start with uniform joint-angle noise of ±joint_noise rad drawn from ``seed``."""
    data = standing_state(model)
    if joint_noise > 0:
        rng = np.random.default_rng(seed)
        data.qpos[7:] += rng.uniform(-joint_noise, joint_noise, size=model.nu)
        mujoco.mj_forward(model, data)
    return data


def run_episode(
    model: mujoco.MjModel,
    controller: Controller,
    duration: float,
    seed: int = 0,
    joint_noise: float = 0.02,
    progress=None,
    initial: mujoco.MjData | None = None,
    realtime: bool = False,
    pushes: tuple[Push, ...] = (),
) -> Trajectory:
    """Run ``controller`` for ``duration`` s from a seeded standing start, or from a copy of ``initial``.

    ``realtime``: the world is paced by the wall clock (asynchronous planning); if the machine cannot keep
    up, the episode runs slower and ``Trajectory.real_time_factor`` (< 1) says by how much.
    ``pushes``: forces on the robot, applied on the world side only (the controller is not told).
    """
    push_schedule = PushSchedule(model, pushes, POLICY_DT, GAIT_PERIOD)
    if initial is not None:
        data = mujoco.MjData(model)
        mujoco.mj_copyData(data, model, initial)
    else:
        data = perturbed_start(model, seed, joint_noise)
    controller.reset(data)
    steps = int(round(duration / model.opt.timestep))
    rec = {k: [] for k in ("time", "qpos", "vel", "q_des", "act_time")}
    rec["max_lag"] = 0.0
    fall_time = None
    wall_start = time.perf_counter()
    t_start = data.time
    try:
        fall_time = _simulate(model, data, controller, steps, rec, realtime, wall_start, t_start, progress,
                              push_schedule)
    finally:
        end_episode = getattr(controller, "end_episode", None)  # planner threads stop with the episode
        if end_episode is not None:
            end_episode()
    wall = time.perf_counter() - wall_start
    qpos = np.array(rec["qpos"])
    return Trajectory(
        time=np.array(rec["time"]),
        qpos=qpos,
        base_pos=qpos[:, 0:3],
        base_quat=qpos[:, 3:7],
        base_lin_vel=np.array(rec["vel"]),
        q_des=np.array(rec["q_des"]),
        fell=fall_time is not None,
        fall_time=fall_time,
        wall_time=wall,
        real_time_factor=(data.time - t_start) / wall if wall > 0 else float("inf"),
        act_time=np.array(rec["act_time"]),
        max_lag=rec["max_lag"],
    )


def _simulate(model, data, controller, steps, rec, realtime, wall_start, t_start, progress, pushes):
    for i in range(steps):
        if realtime:
            lag = (data.time - t_start) - (time.perf_counter() - wall_start)
            if lag > 0:
                time.sleep(lag)
            else:
                rec["max_lag"] = max(rec["max_lag"], -lag)
        t_act = time.perf_counter()
        q_des = controller.act(data)
        rec["act_time"].append(time.perf_counter() - t_act)
        rec["time"].append(data.time)
        rec["qpos"].append(data.qpos.copy())
        rec["vel"].append(data.qvel[0:3].copy())
        rec["q_des"].append(np.array(q_des, dtype=float))
        data.ctrl[:] = q_des
        pushes.apply(data)
        mujoco.mj_step(model, data)
        if not np.all(np.isfinite(data.qpos)):
            raise FloatingPointError(f"world simulation produced a non-finite state at t = {data.time:.3f} s")
        if data.qpos[2] < FALL_HEIGHT:
            return data.time
        if progress is not None:
            progress(i + 1, steps)
    return None


def run_task(model: mujoco.MjModel, controller: Controller, task, seed: int = 0, **options) -> Trajectory:
    """One episode of a Task (its duration and pushes); ``options`` go to run_episode."""
    return run_episode(model, controller, task.duration, seed=seed, pushes=task.pushes, **options)
