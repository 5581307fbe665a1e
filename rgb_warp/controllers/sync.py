"""Synchronous RGB: the world waits while the planner plans (deterministic)."""
from __future__ import annotations

import mujoco
import numpy as np

from rgb_warp.backends.base import SimState
from rgb_warp.controllers.rgb import RGBController
from rgb_warp.controllers.rl import RLController
from rgb_warp.mppi import KnotMPPI

REPLAN_RATE = 280.0  # [Hz] of simulated time: the paper's average planner update rate


class SyncRGB(RGBController):
    """Plans every 1/replan_rate s of simulated time from the world's current state."""

    def __init__(self, prior: RLController, planner: KnotMPPI, active: bool, replan_rate: float = REPLAN_RATE,
                 warm_start: bool = True):
        if not replan_rate > 0:
            raise ValueError(f"replan_rate must be > 0 Hz, got {replan_rate}")
        super().__init__(prior, [planner], active, warm_start)
        self.replan_period = 1.0 / replan_rate

    def reset(self, data: mujoco.MjData) -> None:
        super().reset(data)
        self.next_plan_time = float(data.time)

    def act(self, data: mujoco.MjData) -> np.ndarray:
        q_rl = self.prior.act(data)
        if not self.active:
            return q_rl
        if self._latest is None or data.time + 1e-9 >= self.next_plan_time:
            self._latest = self.make_plan(self.planner, SimState.from_data(data), q_rl, self.prior.generation,
                                          self.prior.current_command)
            self._warm = self._latest.plan
            while self.next_plan_time <= data.time + 1e-9:
                self.next_plan_time += self.replan_period
        return self.apply(self._latest, data.time, q_rl)
