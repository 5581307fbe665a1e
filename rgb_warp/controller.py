"""Controllers the loop can run: the pure RL prior, and (see RLGuidedMPPI) the prior refined by MPPI."""
from __future__ import annotations

import mujoco
import numpy as np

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
