"""Build the pieces of one run (policy, models, backend, planners, controller) from the config tree."""
from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import torch

from rgb_warp.assets import Assets, ensure_assets, policy_path
from rgb_warp.backends.base import RolloutBackend
from rgb_warp.config import LoopConfig, PlannerModelConfig, resolve_backend, resolve_loop
from rgb_warp.controllers import AsyncRGB, RLController, SyncRGB
from rgb_warp.foresight import EpisodeForesight, forecast_model
from rgb_warp.guidance import EpisodeGuidance, command_limits, guides, lateral_reference
from rgb_warp.mppi import Gains, KnotMPPI, MPPIConfig
from rgb_warp.prediction import StatePredictor
from rgb_warp.prior import Policy
from rgb_warp.robot import PlannerModelOptions, RobotInfo, build_model, build_planner_model, robot_info
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.rollout_prior import RolloutPrior, chunk_steps
from rgb_warp.tasks import Task


@dataclass
class Setup:
    assets: Assets
    policy: Policy
    world: mujoco.MjModel
    planner_model: mujoco.MjModel
    info: RobotInfo
    visual: mujoco.MjModel | None = None  # the world with meshes, built on first use (only rendering needs it)

    def visual_world(self) -> mujoco.MjModel:
        if self.visual is None:
            self.visual = build_model(self.policy.meta.kp, self.policy.meta.kd, visual=True,
                                      assets=ensure_assets(self.assets.root, meshes=True))
        return self.visual

    def gains(self) -> Gains:
        return Gains(self.policy.meta.kp, self.policy.meta.kd, self.info.effort_limit)


def planner_options(kind: str = "full", timestep: float | None = None, **overrides) -> PlannerModelOptions:
    """The planner model's options by preset name (see PlannerModelConfig)."""
    return PlannerModelConfig(kind, timestep, overrides.get("integrator"), overrides.get("jacobian")).options()


def load_setup(policy: str = "fastsac", assets: Assets | None = None, device: str = "cpu",
               planner: PlannerModelOptions | None = None) -> Setup:
    """The world, the policy and the planner's model. ``planner`` None plans on the world's full physics; the command
    line and the suite plan on ``rgb_warp.config.PlannerModelConfig().options()`` (the 'fast' model) instead."""
    assets = assets or ensure_assets()
    pol = Policy(policy_path(policy, assets), device=device)
    world = build_model(pol.meta.kp, pol.meta.kd, assets=assets)
    info = robot_info(world)
    pol.check_robot(info.joint_names)
    # the planner's model: the world's physics without visual geoms, unless simplified on purpose
    planner_model = build_planner_model(pol.meta.kp, pol.meta.kd, planner, assets=assets)
    return Setup(assets, pol, world, planner_model, info)


def make_backend(name: str, model: mujoco.MjModel, config: MPPIConfig, device: str | None = None,
                 num_starts: int = 1, **warp_options) -> RolloutBackend:
    """``num_starts``: episodes planned together (E x N rollouts); ``warp_options`` go to WarpBackend (e.g.
    solver_early_exit)."""
    name = resolve_backend(name)
    steps = config.horizon_steps(model.opt.timestep)
    if config.prior_in_loop:
        warp_options.setdefault("chunk_steps", chunk_steps(model.opt.timestep))
    if name == "mujoco":
        from rgb_warp.backends.mujoco import MujocoBackend

        return MujocoBackend(model, num_starts * config.num_samples, steps, device="cpu", num_starts=num_starts)
    from rgb_warp.backends.warp import WarpBackend

    return WarpBackend(model, num_starts * config.num_samples, steps, device=device, num_starts=num_starts,
                       **warp_options)


def make_planner(setup: Setup, task: Task, config: MPPIConfig, backend: str = "auto", **planner_kwargs) -> KnotMPPI:
    rollout_backend = make_backend(backend, setup.planner_model, config)
    if config.prior_in_loop:
        planner_kwargs.setdefault("rollout_prior", RolloutPrior(setup.policy, setup.info.q_default,
                                                                config.num_samples, rollout_backend.device))
    return KnotMPPI(config, rollout_backend, setup.info.joint_names, torch.tensor(setup.info.joint_range),
                    task.cost(), setup.gains(), **planner_kwargs)


def _foresight(setup: Setup, recovery, seconds: float) -> EpisodeForesight | None:
    if seconds <= 0:
        return None
    return EpisodeForesight(forecast_model(setup.world, setup.planner_model, recovery.foresight_model), seconds)


def make_controller(setup: Setup, task: Task, kind: str, planner: MPPIConfig | None = None, backend: str = "auto",
                    loop: LoopConfig | None = None, robustness: RobustnessConfig | None = None):
    """'rl': the prior alone; 'rgb': the prior refined by MPPI in the loop's mode (threads: async only), with
    ``robustness`` (default RobustnessConfig()): it yields to the prior while the robot recovers from a push, and
    far off the task's lateral reference the prior is commanded back to it."""
    if kind not in ("rl", "rgb"):
        raise ValueError(f"unknown controller {kind!r}; choose 'rl' or 'rgb'")
    robustness = robustness or RobustnessConfig()
    config = planner or MPPIConfig()
    active = kind == "rgb" and not task.cost().empty
    if active:
        robustness.check_task(task)
    guided = active and guides(robustness.guidance, task, config.prior_in_loop)
    limits = command_limits(setup.policy.meta.command_ranges)
    guidance = EpisodeGuidance(robustness.guidance, lateral_reference(task), limits) if guided else None
    prior = RLController(setup.policy, setup.info.q_default, task.command, setup.world.opt.timestep, guidance)
    if kind == "rl":
        return prior
    backend = resolve_backend(backend)
    loop = resolve_loop(loop or LoopConfig(), backend)
    # delay compensation (rgb_warp.prediction): by default on unless the prior is in the loop, where the controller
    # refuses it
    compensate = loop.delay_compensation if loop.delay_compensation is not None else not config.prior_in_loop
    foresight = robustness.recovery.foresight_seconds(loop.mode, config.prior_in_loop)
    if loop.mode == "sync":
        return SyncRGB(prior, make_planner(setup, task, config, backend), active, loop.replan_rate, loop.warm_start,
                       robustness.recovery, loop.plan_delay, StatePredictor(setup.world) if compensate else None,
                       loop.planner_threads, _foresight(setup, robustness.recovery, foresight))
    # each further planner thread has its own noise stream
    planners = [make_planner(setup, task, replace(config, seed=config.seed + 7919 * k), backend)
                for k in range(loop.planner_threads)]
    predictors = [StatePredictor(setup.world) for _ in planners] if compensate else None
    return AsyncRGB(prior, planners, active, loop.warm_start, robustness.recovery, predictors)
