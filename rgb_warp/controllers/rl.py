"""Pure RL: the policy's joint target at 50 Hz, held between policy steps."""
from __future__ import annotations

import copy

import mujoco
import numpy as np

from rgb_warp.prior import POLICY_DT, Policy, PriorController
from rgb_warp.rollout_prior import PriorContext, prior_context
from rgb_warp.schedules import CommandSchedule


class RLController:
    """The prior alone. ``command``: (vx, vy, wz) or a CommandSchedule; the policy gets the command of the
    current time at each of its steps; with ``guidance`` (rgb_warp.guidance, RGB's only) the guided command."""

    def __init__(self, policy: Policy, q_default: np.ndarray, command, physics_dt: float, guidance=None):
        self.policy = policy
        self.q_default = q_default
        self.command = command if isinstance(command, CommandSchedule) else CommandSchedule.constant(command)
        self.physics_dt = physics_dt
        self.decimation = int(round(POLICY_DT / physics_dt))
        self.guidance = guidance
        self.reset(None)

    def reset(self, data: mujoco.MjData | None) -> None:
        self.prior = PriorController(self.policy, self.q_default)
        self.step_count = 0
        self.stepped = False
        self.command_offset = np.zeros(3)  # added to the command the policy sees (a planner sets it)
        self.generation = 0  # how many targets the policy has produced: which prior target q_des is
        self.q_des = np.array(self.q_default, dtype=float)
        self.current_command = np.asarray(self.command.first(), dtype=float)
        self.task_command = self.current_command  # the schedule's, before the guidance
        self.pushed = False  # the robot recovers from a push (RGB's recovery gate sets it): the guidance's speed
        if self.guidance is not None and data is not None:
            self.guidance.reset(data.qpos)

    def act(self, data: mujoco.MjData) -> np.ndarray:
        self.stepped = self.step_count % self.decimation == 0  # a new target this step
        if self.stepped:
            self.current_command = self.task_command = np.asarray(self.command(data.time), dtype=float)
            if self.guidance is not None:
                self.current_command = self.guidance.command(data.time, self.current_command, data.qpos,
                                                              self.pushed)
            self.q_des = self.prior.targets(data.qpos, data.qvel, self.current_command, self.command_offset)
            self.generation += 1
        self.step_count += 1
        return self.q_des

    def forecaster(self) -> RLController:
        """A copy that acts on from this step without touching this prior (delay compensation runs it on the
        predicted states: rgb_warp.prediction)."""
        twin = copy.copy(self)
        twin.prior = self.prior.copy()
        return twin

    def rollout_context(self, t: float, num_policy_steps: int) -> PriorContext:
        """What a prior-in-the-loop plan starting now (just after a policy step) needs of this prior."""
        return prior_context(self.prior.clock, self.command, self.prior.last_action.cpu().numpy(), t,
                             num_policy_steps)

    def close(self) -> None:
        pass
