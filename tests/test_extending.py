"""Extending rgb_warp from user code: a new cost term, a new task, a new backend and a new sampler, each written
in this one file against the public API (no edit of the package)."""
import numpy as np
import torch

from rgb_warp.backends.base import Rollout, RolloutBackend
from rgb_warp.backends.mujoco import MujocoBackend
from rgb_warp.costs import register
from rgb_warp.factory import make_controller
from rgb_warp.loop import run_episode
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import KnotMPPI, MPPIConfig
from rgb_warp.schedules import PiecewiseLinear
from rgb_warp.tasks import Task


@register("pelvis_roll")
def pelvis_roll(rollout, ctx, roll_des=0.0):  # -> [N, T] running cost per step
    qw, qx, qy, qz = rollout.qpos[..., 3:7].unbind(-1)
    roll = torch.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    return (roll - roll_des) ** 2


LANE_CHANGE = Task("my_lane_change", 0.3, (1.0, 0.0, 0.0),
                   {"lateral_position": {"weight": 25.0, "y_des": PiecewiseLinear((0.0, 0.3), (0.0, 0.1))},
                    "heading": 25.0, "pelvis_roll": 10.0},
                   tracking=("lateral_rmse",))


class AntitheticSampler:
    """Mirrored noise pairs (eps, -eps): the sample mean is exactly the nominal."""

    def __init__(self, sigma, num_samples, generator):
        self.sigma, self.num_samples, self.generator = sigma, num_samples, generator

    def __call__(self, mean):
        shape = ((self.num_samples - 1) // 2, *mean.shape)
        half = torch.randn(shape, generator=self.generator, device=mean.device) * self.sigma
        zero = torch.zeros(1, *mean.shape, device=mean.device)
        eps = torch.cat([zero, half, -half])
        return torch.cat([eps, zero.expand(self.num_samples - len(eps), *mean.shape)])


class CountingBackend(RolloutBackend):
    """A new backend: here a wrapper that counts rollouts around the plain-MuJoCo one."""

    name = "counting"

    def __init__(self, model, num_samples, horizon_steps):
        super().__init__(model, num_samples, horizon_steps, "cpu")
        self.inner = MujocoBackend(model, num_samples, horizon_steps)
        self.count = 0

    def load_state(self, state):
        self.inner.load_state(state)

    def run_loaded(self, targets) -> Rollout:
        self.count += 1
        return self.inner.run_loaded(targets)

    def close(self):
        self.inner.close()


def test_new_term_and_task_run_closed_loop(setup):
    ctrl = make_controller(setup, LANE_CHANGE, "rgb", MPPIConfig(num_samples=8), backend="mujoco")
    traj = run_episode(setup.world, ctrl, LANE_CHANGE.duration, seed=0)
    ctrl.close()
    m = episode_metrics(traj, LANE_CHANGE)
    assert ctrl.planner.stats.plans > 10 and np.isfinite(m["lateral_rmse"]) and not m["fell"]


def test_new_backend_and_sampler_plan(setup):
    from rgb_warp.profiling import walking_state

    config = MPPIConfig(num_samples=9)
    backend = CountingBackend(setup.planner_model, 9, config.horizon_steps(setup.planner_model.opt.timestep))
    generator = torch.Generator().manual_seed(0)
    sampler = AntitheticSampler(torch.full((29,), 0.2), 9, generator)
    planner = KnotMPPI(config, backend, setup.info.joint_names, torch.tensor(setup.info.joint_range),
                       LANE_CHANGE.cost(), setup.gains(), sampler=sampler)
    state = walking_state(setup, 0.2)
    planner.reset(state.qpos)
    mean = torch.tensor(setup.info.q_default, dtype=torch.float32).expand(2, -1)
    plan = planner.plan(state, mean, mean, command=(1.0, 0.0, 0.0))
    backend.close()
    assert backend.count == 1 and torch.isfinite(plan.costs).all() and plan.ess >= 1.0
    assert torch.allclose(sampler(mean).sum(0), torch.zeros(2, 29), atol=1e-6)
