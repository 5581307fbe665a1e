"""Foresight after a push: the world's model run seconds ahead with the prior as the fallback.

A 20 ms horizon cannot tell which correction leads to a stagger a second later (measured: PPO's walk pushed from
behind fell ~2 s after the push with half the planner's correction, walked on with none or all of it; its turn fell
with none and walked on with all). So while the robot recovers from a push (the recovery gate's window,
RecoveryGate.pushed), at every policy step the world's own model is stepped ``seconds`` ahead from the world's
state (no push: the controller is not told of one) twice: (a) the world executing the latest plan as it will for
one policy period, then the prior alone; (b) the prior alone from now. Where (a) falls and (b) does not, the world
executes the prior alone for that policy period (a shield with the prior as its fallback); where (b) falls while
the gate is open, the gate keeps the planner's whole correction until it closes (the prior alone is no refuge
there). Elsewhere nothing changes: an episode never pushed never forecasts. Variants (RecoveryConfig): the
planner's model instead of the world's, at its own timestep; forecasts at every K-th policy step only, a decision
holding until the next; a shield that holds while the gate stays open (``foresight_shield`` 'window': no flipping
between the prior alone and the blend within one recovery, and no forecasts meanwhile).
"""
from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import torch

from rgb_warp.batched.worlds import copy_state
from rgb_warp.loop import FALL_HEIGHT
from rgb_warp.prior import POLICY_DT


def forecast_model(world: mujoco.MjModel, planner: mujoco.MjModel, which: str) -> mujoco.MjModel:
    """The model the forecasts step (RecoveryConfig.foresight_model): the world's or the planner's (its own
    timestep: the plan's targets sampled at it, as the planner's rollouts do)."""
    model = world if which == "world" else planner
    policy_steps = POLICY_DT / model.opt.timestep
    if abs(policy_steps - round(policy_steps)) > 1e-9:
        raise ValueError(f"foresight on the {which}'s model needs its timestep to divide the policy period "
                         f"({POLICY_DT} s), got {model.opt.timestep} s")
    return model


def decide(plan_falls: torch.Tensor, prior_falls: torch.Tensor, gate_open: torch.Tensor):
    """[E] bool each -> (shielded: the prior alone this policy period, whole: the gate keeps the whole correction)."""
    return plan_falls & ~prior_falls, gate_open & prior_falls


class EpisodeForesight:
    """One episode's forecasts on a copy of the world's MuJoCo state."""

    def __init__(self, model: mujoco.MjModel, seconds: float):
        self.model = model
        self.steps = int(round(seconds / model.opt.timestep))
        self.decimation = int(round(POLICY_DT / model.opt.timestep))  # the forecast prior's steps, at its timestep
        self.data = mujoco.MjData(model)

    def falls(self, data: mujoco.MjData, prior, first_target: np.ndarray,
              planned: Callable[[float, np.ndarray], np.ndarray] | None = None) -> bool:
        """Whether the robot falls within the forecast: from ``data``, first step ``first_target``, then the targets
        of ``prior``'s forecaster (RLController.forecaster: the world's prior, not touched), ``planned(t, q_rl)``
        of them until the prior's next step; a forecast that diverges counts as a fall."""
        d = self.data
        copy_state(d, data)
        forecaster = prior.forecaster()  # called just after the prior's step: the next one a policy period on
        forecaster.decimation, forecaster.step_count = self.decimation, 1
        for k in range(self.steps):
            if k == 0:
                d.ctrl[:] = first_target
            else:
                q_rl = forecaster.act(d)
                d.ctrl[:] = planned(d.time, q_rl) if planned is not None and k < self.decimation else q_rl
            mujoco.mj_step(self.model, d)
            if not (np.all(np.isfinite(d.qpos)) and d.qpos[2] >= FALL_HEIGHT):
                return True
        return False


class BatchForesight:
    """The batched runner's forecasts for E episodes: 2E forecast worlds of the batch's engine (rows :E with the
    plan, E: the prior alone), the prior batched over them; the same rule and arithmetic as EpisodeForesight."""

    def __init__(self, worlds, prior, clock_type, seconds: float, dt: float):
        """dt: the forecast model's timestep."""
        self.worlds, self.prior, self.clock_type = worlds, prior, clock_type
        self.steps, self.dt, self.decimation = int(round(seconds / dt)), dt, int(round(POLICY_DT / dt))

    def falls(self, source, needed: torch.Tensor, prior, clock, first: torch.Tensor, planned, command_at):
        """([E] plan's forecast falls, [E] the prior's) for the ``needed`` [E] episodes of the worlds ``source``:
        rows :E first execute ``first`` [E, J] then ``planned(seconds ahead, q_rl)`` until the prior's next step,
        rows E: the prior's target; ``prior``/``clock`` the batch's (copied, not touched); ``command_at(k, qpos)``
        the forecast prior's command k policy steps ahead."""
        E = needed.shape[0]
        self.worlds.load(source)
        self.prior.last_action.copy_(prior.last_action.repeat(2, 1))
        forecast_clock = self.clock_type(2 * E, clock.phase.device)
        forecast_clock.phase, forecast_clock.standing = clock.phase.repeat(2, 1), clock.standing.repeat(2)
        alive = needed.to(self.worlds.device).repeat(2)
        fell = torch.zeros_like(alive)
        q_rl = first[E:].repeat(2, 1)  # the world's prior target, held until the forecast prior's first step
        for s in range(self.steps):
            if s % self.decimation == 0 and s > 0:
                qpos, qvel = self.worlds.qpos, self.worlds.qvel
                command = command_at(s // self.decimation, qpos)
                phase = forecast_clock.update(command)
                q_rl = self.prior.targets(qpos.to(first.device, torch.float32), qvel.to(first.device, torch.float32),
                                          command.float(), phase.float())
            if s == 0:
                ctrl = first
            elif s < self.decimation:
                ctrl = torch.cat([planned(s * self.dt, q_rl[:E]), q_rl[E:].double()])
            else:
                ctrl = q_rl.double()
            self.worlds.step(ctrl.to(self.worlds.device), alive)
            qpos = self.worlds.qpos  # a forecast that diverged or overflowed its contact buffers counts as a fall
            fallen = alive & (~(torch.isfinite(qpos).all(1) & (qpos[:, 2] >= FALL_HEIGHT)) | self.worlds.overflowed)
            fell, alive = fell | fallen, alive & ~fallen
            if (s % 50 == 49 or self.worlds.device.type == "cpu") and not bool(alive.any()):
                break
        return fell[:E], fell[E:]
