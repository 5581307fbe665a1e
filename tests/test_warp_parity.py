"""MuJoCo Warp (Warp's CPU device here; CUDA where present) against plain MuJoCo, same states and targets.

Tolerances: Warp runs in float32. From a standing state, ten 2 ms steps agree to ~5e-5 in qpos and ~1e-2 in
qvel, the qvel gap appearing at contact onset (stiff foot contacts, solref 0.01, amplify float32 rounding
in the constraint solve). We allow qpos 5e-4 (m, rad), qvel 0.1 (m/s, rad/s), which is still 20x smaller than
what the planner's sigma 0.2 rad noise makes between samples (checked below), so cost rankings are preserved.
"""
import mujoco
import numpy as np
import pytest
import torch

from rgb_warp.backends.base import SimState
from rgb_warp.backends.mujoco import MujocoBackend
from rgb_warp.controllers import RLController
from rgb_warp.costs import CostContext
from rgb_warp.mppi import KnotMPPI, MPPIConfig
from rgb_warp.robot import standing_state
from rgb_warp.rollout_prior import PriorContext, RolloutPrior, closed_loop_rollout
from rgb_warp.tasks import get_task

warp_backend = pytest.importorskip("rgb_warp.backends.warp")
N, T = 4, 10
QPOS_TOL, QVEL_TOL = 5e-4, 0.1
DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])


@pytest.fixture(scope="module", params=DEVICES)
def backends(request, model):
    return warp_backend.WarpBackend(model, N, T, device=request.param), MujocoBackend(model, N, T)


@pytest.fixture(scope="module")
def start_states(model, policy, info):
    """Standing, and two mid-stride states with feet in contact, from a pure-RL walk."""
    data = standing_state(model)
    states = {"standing": SimState.from_data(data)}
    ctrl = RLController(policy, info.q_default, (1.0, 0.0, 0.0), model.opt.timestep)
    ctrl.reset(data)
    for step in range(1, 601):
        data.ctrl[:] = ctrl.act(data)
        mujoco.mj_step(model, data)
        if step in (375, 600):
            assert data.ncon > 0
            states[f"walking_{step}"] = SimState.from_data(data)
    return states


def _targets(state, info, sigma, seed):
    g = torch.Generator().manual_seed(seed)
    base = torch.tensor(info.q_default, dtype=torch.float32)
    return (base + sigma * torch.randn(N, 1, 29, generator=g)).expand(N, T, 29).contiguous()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["standing", "walking_375", "walking_600"])
def test_parity_rollouts(backends, start_states, info, name):
    warp, ref = backends
    state = start_states[name]
    targets = _targets(state, info, 0.05, seed=1)
    rw, rm = warp.rollout(state, targets), ref.rollout(state, targets)
    assert not rw.overflow.any(), "contact/constraint buffers overflowed"
    torch.testing.assert_close(rw.qpos.cpu(), rm.qpos, atol=QPOS_TOL, rtol=0)
    torch.testing.assert_close(rw.qvel.cpu(), rm.qvel, atol=QVEL_TOL, rtol=0)
    # every cost feature: the straight-walk and squat costs, per sample
    for exp in ("straight_walk", "squat"):
        cost = get_task(exp).cost()
        start = torch.as_tensor(start_states["standing"].qpos, dtype=torch.float32)
        sw = cost(rw, _context(start, rw.qpos.device)).cpu()
        sm = cost(rm, _context(start, "cpu"))
        torch.testing.assert_close(sw, sm, atol=1e-4, rtol=1e-3)


def _context(start: torch.Tensor, device) -> CostContext:
    zeros = torch.zeros(29, device=device)
    return CostContext(start.to(device), torch.zeros(3, device=device), torch.zeros(T, 29, device=device), zeros,
                       zeros, zeros + torch.inf, torch.zeros(2, device=device))


@pytest.mark.slow
def test_parity_pd_actuator_forces(backends, start_states, info, policy):
    """The PD actuators (position-actuator mismatches were an upstream issue): the first step's
    joint-velocity change must match, which depends on the actuator force through the whole step."""
    warp, ref = backends
    state = start_states["walking_375"]
    targets = _targets(state, info, 0.3, seed=2)  # big errors: some actuators saturate at the effort limit
    rw, rm = warp.rollout(state, targets), ref.rollout(state, targets)
    tau = policy.meta.kp * (targets[:, 0].numpy() - state.qpos[7:]) - policy.meta.kd * state.qvel[6:]
    assert np.any(np.abs(tau) > info.effort_limit), "test must exercise force clipping"
    torch.testing.assert_close(rw.qvel[:, 0].cpu(), rm.qvel[:, 0], atol=QVEL_TOL, rtol=0)


@pytest.mark.slow
def test_parity_same_mppi_choice(backends, start_states, info):
    """The same MPPI update with either backend ranks samples alike and picks the same best sample."""
    warp, ref = backends
    state = start_states["walking_600"]
    cost = get_task("straight_walk").cost()
    # the same knot noise for both (CPU and CUDA generators differ for one seed); sample 0 is the mean
    noise = 0.2 * torch.randn(N, 2, 29, generator=torch.Generator().manual_seed(7))
    noise[0] = 0.0
    results = []
    for backend in (warp, ref):
        on_device = noise.to(backend.device)
        planner = KnotMPPI(MPPIConfig(num_samples=N, sigma=0.2), backend, info.joint_names,
                           torch.tensor(info.joint_range), cost, sampler=lambda mean, eps=on_device: eps)
        mean = torch.tensor(info.q_default, dtype=torch.float32).expand(2, 29)
        plan = planner.plan(state, mean)
        if backend is warp:
            assert planner.graph_mode == {"cuda": "plan", "cpu": "horizon"}[backend.device.type]
        results.append(plan.costs.cpu())
    cw, cm = results
    assert int(cw.argmin()) == int(cm.argmin())
    assert torch.equal(torch.argsort(cw), torch.argsort(cm))
    assert float(cm.max() - cm.min()) > 10 * float((cw - cm).abs().max())  # differences far below the spread


def test_capacity_is_sized_from_model(model):
    nconmax, njmax = warp_backend.contact_capacity(model)
    assert nconmax >= 2 * model.npair and njmax >= 4 * nconmax


@pytest.mark.slow
def test_overflow_is_detected(model, start_states, info):
    """A deliberately tiny contact buffer must be reported per world, never silently ignored."""
    tiny = warp_backend.WarpBackend(model, N, 2, device="cpu", nconmax=1, njmax=8)
    state = start_states["walking_375"]
    r = tiny.rollout(state, torch.tensor(info.q_default, dtype=torch.float32).expand(N, 2, 29).contiguous())
    assert r.overflow.all()
    assert r.diverged().all()
    # the Newton iteration limit is a planner-model choice: no per-world printf from the solver kernel
    assert not tiny.m.opt.warn_overflow & int(warp_backend.mjw.OverflowType.ITERATIONS)


@pytest.mark.slow
@pytest.mark.skipif(not torch.cuda.is_available(), reason="whole-plan CUDA graphs need a GPU")
def test_graphed_plan_matches_eager_plan(model, start_states, info):
    """The captured planning iteration (spline, rollout, cost, weights, update) gives the eager result for the
    same noise, and its noise (drawn inside the graph) is fresh on every replay."""
    state = start_states["walking_600"]
    cost = get_task("straight_walk").cost()
    mean = torch.tensor(info.q_default, dtype=torch.float32).expand(2, 29)
    noise = (0.2 * torch.randn(64, 2, 29, generator=torch.Generator().manual_seed(3))).cuda()
    knots = {}
    for capture in (True, False):
        backend = warp_backend.WarpBackend(model, 64, T, device="cuda")
        planner = KnotMPPI(MPPIConfig(num_samples=64), backend, info.joint_names, torch.tensor(info.joint_range),
                           cost, sampler=lambda m: noise, capture_plan=capture)
        knots[capture] = planner.plan(state, mean).knots.cpu()
        assert planner.graph_mode == ("plan" if capture else "horizon")
    torch.testing.assert_close(knots[True], knots[False], atol=1e-4, rtol=0)
    assert not torch.allclose(knots[True], mean)  # the update did something
    backend = warp_backend.WarpBackend(model, 64, T, device="cuda")
    planner = KnotMPPI(MPPIConfig(num_samples=64, seed=3), backend, info.joint_names, torch.tensor(info.joint_range),
                       cost)
    first, second = (planner.plan(state, mean) for _ in range(2))
    assert planner.graph_mode == "plan"
    assert torch.isfinite(first.costs).all() and not torch.equal(first.costs, second.costs)


def _closed_loop(backend, policy, info, state, residual):
    """Zero/noisy residuals on the prior rolled out closed loop (two policy periods) from a walking state."""
    prior = RolloutPrior(policy, info.q_default, residual.shape[0], backend.device)
    context = torch.tensor([0.0] * 29 + [0.5, -2.6] + [1.0, 0.0, 0.0], device=backend.device)
    first = torch.tensor(info.q_default, dtype=torch.float32, device=backend.device)
    offsets = torch.zeros(*residual.shape[:2], 3, device=backend.device)
    offsets[:, :, 2] = 0.2  # a turn command
    backend.load_state(state)
    return closed_loop_rollout(backend, residual.to(backend.device), offsets, first, prior, context, 2, 10)


@pytest.mark.slow
@pytest.mark.parametrize("device", DEVICES)
def test_parity_closed_loop_rollouts(model, policy, info, start_states, device):
    """The prior-in-the-loop chunks (chunk graphs + a torch policy call between them) on MuJoCo Warp agree with
    chained mujoco.rollout chunks, within the open-loop tolerances."""
    state = start_states["walking_375"]
    residual = 0.05 * torch.randn(N, 20, 29, generator=torch.Generator().manual_seed(5))
    warp = warp_backend.WarpBackend(model, N, 20, device=device, chunk_steps=10)
    assert set(warp.graphs) == {(0, 20), (0, 10), (10, 20)}
    rw = _closed_loop(warp, policy, info, state, residual)
    rm = _closed_loop(MujocoBackend(model, N, 20), policy, info, state, residual)
    assert (rw.qpos.cpu() - rm.qpos).abs().max() < QPOS_TOL
    assert (rw.qvel.cpu() - rm.qvel).abs().max() < QVEL_TOL
    assert (rw.targets.cpu() - rm.targets).abs().max() < 1e-2  # the second period's policy targets


@pytest.mark.slow
@pytest.mark.skipif(not torch.cuda.is_available(), reason="whole-plan CUDA graphs need a GPU")
def test_graphed_closed_loop_plan_matches_eager_plan(model, policy, info, start_states):
    """Prior in the loop: the whole plan, policy calls between the chunks included, is one CUDA graph and gives
    the eager plan's knots for the same noise."""
    state = start_states["walking_600"]
    config = MPPIConfig(num_samples=64, horizon=0.06, prior_in_loop=True)
    mean = torch.cat([torch.tensor(info.q_default, dtype=torch.float32), torch.zeros(3)]).expand(2, 32)
    noise = (0.2 * torch.randn(64, 2, 32, generator=torch.Generator().manual_seed(3))).cuda()
    context = PriorContext(np.zeros(29), np.array([[0.5, -2.6], [0.6, -2.5]]), np.array([[1.0, 0, 0]] * 2))
    knots = {}
    for capture in (True, False):
        backend = warp_backend.WarpBackend(model, 64, 30, device="cuda", chunk_steps=10)
        planner = KnotMPPI(config, backend, info.joint_names, torch.tensor(info.joint_range),
                           get_task("straight_walk").cost(), sampler=lambda m: noise, capture_plan=capture,
                           rollout_prior=RolloutPrior(policy, info.q_default, 64, "cuda"))
        knots[capture] = planner.plan(state, mean, prior_context=context).knots.cpu()
        assert planner.graph_mode == ("plan" if capture else "horizon")
    torch.testing.assert_close(knots[True], knots[False], atol=1e-4, rtol=0)
    assert not torch.allclose(knots[True], mean)
