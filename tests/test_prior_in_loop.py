"""The prior-in-the-loop mode: closed-loop prior rollouts, residual knots (rgb_warp.rollout_prior)."""
import mujoco
import numpy as np
import pytest
import torch

from rgb_warp.backends.base import RolloutBackend, SimState
from rgb_warp.backends.mujoco import MujocoBackend
from rgb_warp.config import LoopConfig
from rgb_warp.controllers import RLController
from rgb_warp.costs import COST_TERMS
from rgb_warp.factory import make_controller, make_planner
from rgb_warp.loop import perturbed_start, run_episode
from rgb_warp.mppi import KnotMPPI, MPPIConfig
from rgb_warp.rollout_prior import RolloutPrior, chunk_steps, closed_loop_rollout, policy_steps
from rgb_warp.suite import run_suite, smoke
from rgb_warp.tasks import get_task

WALK = get_task("straight_walk")
CL = MPPIConfig(num_samples=4, horizon=0.1, prior_in_loop=True)


def _walking(setup, seconds=1.0):
    """A world mid-walk under pure RL, just after one of the prior's steps (as a plan would see it)."""
    rl = RLController(setup.policy, setup.info.q_default, (1.0, 0.0, 0.0), setup.world.opt.timestep)
    data = perturbed_start(setup.world, 0, 0.02)
    rl.reset(data)
    for _ in range(int(round(seconds / setup.world.opt.timestep))):
        data.ctrl[:] = rl.act(data)
        mujoco.mj_step(setup.world, data)
    target = rl.act(data)
    assert rl.stepped
    return rl, data, target


def _nominal_rollout(setup, planner, rl, data, target):
    planner.backend.load_state(SimState.from_data(data))
    context = torch.as_tensor(rl.rollout_context(data.time, planner.policy_steps).flat(), dtype=torch.float32)
    residual = torch.zeros(planner.config.num_samples, planner.horizon_steps, 29, device=planner.device)
    return _run(planner, residual, target, context)


def _run(planner, residual, target, context, offsets=None):
    offsets = torch.zeros(*residual.shape[:2], 3) if offsets is None else offsets
    return closed_loop_rollout(planner.backend, residual, offsets, torch.as_tensor(target, dtype=torch.float32),
                               planner.rollout_prior, context, planner.policy_steps,
                               chunk_steps(planner.backend.timestep))


def test_nominal_closed_loop_rollout_is_the_world_under_the_prior(setup):
    """Zero residual on the world's own model: each rollout is the pure prior, policy steps included (the gait
    clock, the last action and the command are handed over right)."""
    planner = make_planner(setup, WALK, CL, "mujoco")
    assert planner.backend.timestep == setup.world.opt.timestep
    rl, data, target = _walking(setup)
    rollout = _nominal_rollout(setup, planner, rl, data, target)
    world = []
    data.ctrl[:] = target
    for _ in range(planner.horizon_steps):
        mujoco.mj_step(setup.world, data)
        world.append(data.qpos.copy())
        data.ctrl[:] = rl.act(data)
    world = torch.as_tensor(np.array(world), dtype=torch.float32)
    assert planner.policy_steps == 5
    for k in range(CL.num_samples):
        torch.testing.assert_close(rollout.qpos[k], world, atol=1e-5, rtol=0)
    planner.backend.close()


def test_residual_changes_the_prior_targets_it_is_added_to(setup):
    """The rollouts' targets are the policy's targets + the residual, the policy reacting to its own state."""
    planner = make_planner(setup, WALK, CL, "mujoco")
    rl, data, target = _walking(setup)
    nominal = _nominal_rollout(setup, planner, rl, data, target)
    nominal_targets = nominal.targets.clone()
    residual = torch.zeros(CL.num_samples, planner.horizon_steps, 29)
    residual[1] = 0.05
    context = torch.as_tensor(rl.rollout_context(data.time, planner.policy_steps).flat(), dtype=torch.float32)
    pushed = _run(planner, residual, target, context)
    chunk = chunk_steps(planner.backend.timestep)
    first = slice(0, chunk)
    torch.testing.assert_close(pushed.targets[1, first], nominal_targets[1, first] + 0.05)
    later = pushed.targets[1, chunk:] - nominal_targets[1, chunk:]
    assert not torch.allclose(later, torch.full_like(later, 0.05), atol=1e-3)  # the policy saw the new state
    torch.testing.assert_close(pushed.targets[0], nominal_targets[0])
    torch.testing.assert_close(pushed.targets, pushed.prior_targets + residual)
    distance = COST_TERMS["prior_distance"](pushed, None)  # the residual's size, not the distance to q_rl(t0)
    assert distance[0].abs().max() == 0 and distance[1].min() > 0
    offsets = torch.zeros(CL.num_samples, planner.horizon_steps, 3)
    offsets[2, :, 1] = 0.3  # vy: the policy steers sideways, the joints follow without a residual
    steered = _run(planner, torch.zeros_like(residual), target, context, offsets)
    torch.testing.assert_close(steered.targets[2, first], nominal_targets[2, first])
    assert (steered.targets[2, chunk:] - nominal_targets[2, chunk:]).abs().max() > 1e-3
    torch.testing.assert_close(steered.targets[0], nominal_targets[0])
    planner.backend.close()


def test_one_sample_is_pure_rl(setup):
    """N = 1 is the nominal alone: RGB with the prior in the loop executes the prior's targets."""
    task = WALK.with_(duration=0.5)
    rl = make_controller(setup, task, "rl")
    rgb = make_controller(setup, task, "rgb", MPPIConfig(num_samples=1, horizon=0.06, prior_in_loop=True),
                          backend="mujoco", loop=LoopConfig(mode="sync"))
    a, b = (run_episode(setup.world, c, task.duration, seed=0) for c in (rl, rgb))
    assert rgb.planner.stats.plans == 25  # one per prior step
    np.testing.assert_allclose(a.qpos, b.qpos, atol=1e-5)
    rgb.close()


def test_prior_in_the_loop_walks_and_tracks(setup):
    task = WALK.with_(duration=2.0)
    ctrl = make_controller(setup, task, "rgb", MPPIConfig(num_samples=16, horizon=0.1, prior_in_loop=True),
                           backend="mujoco", loop=LoopConfig(mode="sync"))
    traj = run_episode(setup.world, ctrl, task.duration, seed=0)
    ctrl.close()
    assert not traj.fell and ctrl.planner.stats.plans == 100
    assert ctrl.planner.stats.diverged_rollouts == 0


def test_suite_smallest_case_with_the_prior_in_the_loop():
    config = MPPIConfig(num_samples=4, horizon=0.1, prior_in_loop=True, joints="none", command_sigma=0.3)
    runs = run_suite(smoke(), config)
    rgb = next(r for r in runs if r["controller"] == "rgb")
    assert not rgb["fell"] and 0 < rgb["plans"] <= rgb["duration"] / 0.02 + 1  # at the prior's steps


def test_bad_configurations_are_refused(setup):
    class Opaque(MujocoBackend):  # a backend that cannot roll out in chunks
        run_chunk = RolloutBackend.run_chunk

    model = setup.planner_model
    backend = Opaque(model, 4, CL.horizon_steps(model.opt.timestep))
    prior = RolloutPrior(setup.policy, setup.info.q_default, 4, "cpu")
    args = (setup.info.joint_names, torch.tensor(setup.info.joint_range), WALK.cost())
    with pytest.raises(ValueError, match="rolls out in chunks"):
        KnotMPPI(CL, backend, *args, rollout_prior=prior)
    with pytest.raises(ValueError, match="needs a RolloutPrior"):
        KnotMPPI(CL, backend, *args)
    with pytest.raises(ValueError, match="divides the policy period"):
        chunk_steps(0.003)
    planner = make_planner(setup, WALK, CL, "mujoco")
    state = SimState.from_data(perturbed_start(setup.world, 0, 0.0))
    knots = torch.zeros(2, 32)
    with pytest.raises(ValueError, match="prior context"):
        planner.plan(state, knots)
    with pytest.raises(ValueError, match="knots x channels"):
        planner.plan(state, torch.zeros(2, 29))
    with pytest.raises(ValueError, match="at least two policy periods"):
        MPPIConfig(prior_in_loop=True)
    with pytest.raises(ValueError, match="nothing to sample"):
        MPPIConfig(prior_in_loop=True, horizon=0.1, joints="none")
    with pytest.raises(ValueError, match="needs prior_in_loop"):
        MPPIConfig(command_sigma=0.1)
    assert policy_steps(0.02) == 1 and policy_steps(0.1) == 5 and policy_steps(0.11) == 6
    planner.backend.close()
