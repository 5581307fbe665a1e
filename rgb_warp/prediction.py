"""Delay compensation: a plan starts from the world's state predicted for when it takes effect.

A planner that needs d seconds plans from a state d old by the time its plan is applied (measured on an H200, async
with two planner threads: ~7 ms of a 20 ms horizon), and the world has moved on under the previous plan meanwhile.
Simulated in sync mode with --plan-delay, that delay alone took the paper's walk from 0.0228 to 0.0289 m lateral
RMSE and the squat from 0.0021 to 0.0087 m. So the plan starts instead from the state now stepped d further on the
world's model with the targets the world executes in the meantime: the plans handed over so far, on the targets of
a copy of the world's prior that acts on the predicted states (RLController.forecaster). The prediction is exact
where nothing unforeseen (a push) happens in those few steps. Measured (CPU sync, 6 ms, two plans in flight):
walk 0.0272 -> 0.0259 m, heading 0.094 -> 0.074 deg, squat 0.0042 -> 0.0031 m.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import mujoco
import numpy as np

from rgb_warp.backends.base import SimState


def delay_steps(delay: float, dt: float) -> int:
    """World steps until a plan d seconds late takes effect: the first step at or after d."""
    return max(0, math.ceil(delay / dt - 1e-9))


class StatePredictor:
    """Steps a copy of a world state on the world's model (CPU MuJoCo, no pushes: the planner is not told of
    them); one per planner thread (it owns its MjData)."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.data = mujoco.MjData(model)

    def predict(self, state: SimState, steps: int, target: Callable[[int, mujoco.MjData], np.ndarray]) -> SimState:
        """``state`` after ``steps`` world steps, step k with the joint targets ``target(k, data)`` (data: the
        predicted state then, as the world's controller would see it). ``self.data`` holds the result after."""
        d = self.data
        d.time = state.time
        d.qpos[:], d.qvel[:], d.act[:], d.qacc_warmstart[:] = state.qpos, state.qvel, state.act, state.qacc_warmstart
        for k in range(steps):
            d.ctrl[:] = target(k, d)
            mujoco.mj_step(self.model, d)
        predicted = SimState.from_data(d)
        predicted.validate()  # a state that blew up in the prediction must not reach the planner
        return predicted


class DelayEstimate:
    """An async planner's delay, for the prediction: the mean over the last ``window`` plans of how old their
    start state was when they reached the world [s]; 0 before the first."""

    def __init__(self, window: int = 32):
        self._ages: deque[float] = deque(maxlen=window)

    def add(self, age: float) -> None:
        self._ages.append(age)

    @property
    def seconds(self) -> float:
        return float(np.mean(self._ages)) if self._ages else 0.0
