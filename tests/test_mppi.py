import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from rgb_warp import spline
from rgb_warp.backends.base import Rollout, RolloutBackend, SimState
from rgb_warp.mppi import KnotMPPI, MPPIConfig, Plan, importance_weights

SUM = lambda r, ctx: r.qpos.sum(dim=(1, 2))  # noqa: E731


def test_importance_weights_stable_and_exact():
    costs = torch.tensor([1000.0, 1000.5, 1003.0])  # huge absolute costs: no overflow
    w = importance_weights(costs, temperature=0.5)
    expected = np.exp(-(np.array([0.0, 0.5, 3.0])) / 0.5)
    np.testing.assert_allclose(w.numpy(), expected / expected.sum(), rtol=1e-6)
    flat = importance_weights(torch.zeros(4), temperature=0.5)
    assert math.isclose(float(1.0 / (flat**2).sum()), 4.0)


def test_diverged_samples_get_no_weight():
    w = importance_weights(torch.tensor([1.0, math.inf, math.nan, 1.0]), temperature=1.0)
    np.testing.assert_allclose(w.numpy(), [0.5, 0.0, 0.0, 0.5])
    assert torch.all(importance_weights(torch.tensor([math.inf, math.nan]), 1.0) == 0)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"num_samples": 0}, "num_samples"),
        ({"sigma": 0.0}, "sigma"),
        ({"sigma": [0.1, -0.2]}, "sigma"),
        ({"sigma": True}, "sigma"),
        ({"sigma": (0.2, True)}, "sigma"),
        ({"temperature": 0.0}, "temperature"),
        ({"horizon": 0.0}, "horizon"),
        ({"num_knots": 0}, "num_knots"),
        ({"interpolation": "quintic"}, "interpolation"),
        ({"iterations": 0}, "iterations"),
        ({"noise": "sobol"}, "noise"),
        ({"leg_sigma": 0.0}, "leg_sigma"),
        ({"leg_sigma": math.nan}, "leg_sigma"),
        ({"leg_sigma": True}, "leg_sigma"),
        ({"walk_leg_sigma": 0.0}, "walk_leg_sigma"),
        ({"walk_leg_sigma": math.inf}, "walk_leg_sigma"),
        ({"carry": -0.1}, "carry must be a share"),
        ({"carry": 1.5}, "carry must be a share"),
        ({"carry": math.nan}, "carry must be a share"),
        ({"carry_joints": "arms"}, "carry_joints"),
        ({"carry_when": "walking"}, "carry_when"),
        ({"carry": 0.5, "prior_in_loop": True, "horizon": 0.1}, "carry keeps a correction"),
    ],
)
def test_invalid_config_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MPPIConfig(**kwargs)


def test_horizon_shorter_than_a_step_and_unknown_joint():
    with pytest.raises(ValueError, match="shorter than one physics step"):
        MPPIConfig(horizon=0.001).horizon_steps(0.002)
    with pytest.raises(ValueError, match="unknown joint names"):
        MPPIConfig(joints=["left_knee_joint", "tail_joint"]).joint_indices(["left_knee_joint"])
    legs = MPPIConfig(joints="legs").joint_indices(["left_hip_pitch_joint", "waist_yaw_joint", "right_knee_joint"])
    assert legs == [0, 2]


class ScriptedBackend(RolloutBackend):
    """Physics-free stand-in for the planner's plumbing: 'qpos' of a rollout is its targets."""

    name = "scripted"

    def __init__(self, num_samples, horizon_steps, nan_rows=()):
        self.num_samples, self.horizon_steps = num_samples, horizon_steps
        self.device, self.timestep = torch.device("cpu"), 0.002
        self.model = SimpleNamespace(nq=3, nu=3)
        self.nan_rows = list(nan_rows)
        self.seen = []

    def load_state(self, state):
        state.validate()

    def run_loaded(self, targets):
        self.seen.append(targets.clone())
        qpos = targets.clone()
        qpos[self.nan_rows] = torch.nan
        return Rollout(qpos, torch.zeros_like(qpos), targets, torch.arange(1, self.horizon_steps + 1) * 0.002,
                       torch.zeros(3), torch.zeros(3))


STATE = SimState(0.0, np.zeros(3), np.zeros(3), np.zeros(0), np.zeros(3))
RANGE = torch.tensor([[-1.0, 1.0]] * 3)


def _planner(N=64, nan_rows=(), cost=SUM, **kw):
    cfg = MPPIConfig(num_samples=N, horizon=0.02, num_knots=2, sigma=0.3, **kw)
    return KnotMPPI(cfg, ScriptedBackend(N, 10, nan_rows), ["a", "b", "c"], RANGE, cost)


def test_samples_include_prior_and_rollouts_respect_limits():
    planner = _planner()
    mean = torch.tensor([[0.9, 0.0, -0.95]] * 2)
    plan = planner.plan(STATE, mean)
    seen = planner.backend.seen
    torch.testing.assert_close(seen[0][0], spline.interpolate(mean, planner.W))  # sample 0 is the prior
    assert torch.all(seen[0] <= 1.0) and torch.all(seen[0] >= -1.0)  # executed targets inside the range
    assert torch.all(plan.knots <= 1.0) and torch.all(plan.knots >= -1.0)
    eps = planner.sampler(mean)
    assert torch.all(eps[0] == 0) and eps[1:].std() > 0.1


def test_equal_costs_near_a_limit_do_not_drift():
    """Zero-mean noise: with all costs equal the update stays at the mean, even next to a joint limit
    (clipping the samples instead pulled it ~0.1 away here)."""
    planner = _planner(N=4096, temperature=1e9, cost=lambda r, ctx: torch.zeros(r.qpos.shape[0]))
    mean = torch.tensor([[0.95, 0.0, -0.95]] * 2)
    plan = planner.plan(STATE, mean)
    torch.testing.assert_close(plan.knots, mean, atol=0.02, rtol=0)


def test_leg_sigma_sets_the_noise_of_the_leg_joints_only():
    cfg = MPPIConfig(num_samples=8, horizon=0.02, num_knots=2, sigma=0.3, leg_sigma=0.1)
    planner = KnotMPPI(cfg, ScriptedBackend(8, 10), ["left_knee_joint", "waist_yaw_joint", "right_ankle_roll_joint"],
                       RANGE, SUM)
    torch.testing.assert_close(planner.sampler.sigma, torch.tensor([0.1, 0.3, 0.1]))


def test_walking_legs_get_walk_leg_sigma_and_standing_legs_keep_sigma():
    """The noise the rollouts see: while the task's command is a walk the legs' is walk_leg_sigma, standing (and
    the other joints always) sigma; a batch of episodes gets each its own, and none: the rule off."""
    joints = ["left_knee_joint", "waist_yaw_joint", "right_ankle_roll_joint"]
    cfg = MPPIConfig(num_samples=2048, horizon=0.02, num_knots=2, sigma=0.3, walk_leg_sigma=0.1, ess_target=0,
                     walk_leg_full_speed=None)
    walking, standing = torch.tensor([0.5, 0.0, 0.0]), torch.zeros(3)
    planner = KnotMPPI(cfg, ScriptedBackend(2048, 10), joints, RANGE, SUM)
    factors = planner.noise_factors(torch.stack([walking, standing, torch.tensor([0.0, 0.0, 0.3])]))
    torch.testing.assert_close(factors, torch.tensor([[1 / 3, 1, 1 / 3], [1, 1, 1], [1 / 3, 1, 1 / 3]]))
    spread = {}
    for name, task_command in (("walk", walking), ("stand", standing), ("default", None)):
        planner.plan(STATE, torch.zeros(2, 3), command=walking, task_command=task_command)
        spread[name] = planner.backend.seen[-1][:, 0].std(dim=0)  # [J] over the samples, first step
    torch.testing.assert_close(spread["walk"], torch.tensor([0.1, 0.3, 0.1]), atol=0.01, rtol=0)
    torch.testing.assert_close(spread["stand"], torch.tensor([0.3, 0.3, 0.3]), atol=0.015, rtol=0)
    torch.testing.assert_close(spread["default"], spread["walk"], atol=0.01, rtol=0)  # no task command: the command's
    planner.plan(STATE, torch.zeros(2, 3), command=walking, task_command=walking, pushed=True)
    torch.testing.assert_close(planner.backend.seen[-1][:, 0].std(dim=0), torch.tensor([0.3, 0.3, 0.3]), atol=0.015,
                               rtol=0)  # recovering from a push: the legs get sigma back
    off = KnotMPPI(replace(cfg, walk_leg_sigma=None), ScriptedBackend(2048, 10), joints, RANGE, SUM)
    assert off.noise_factors(walking[None]) is None


def test_walk_leg_full_speed_scales_the_walking_legs_noise_with_the_commanded_speed():
    """legs' sigma 0.2, walk_leg_sigma 0.1, full at 1 m/s: a slow walk or a turn in place gets 0.1, 0.75 m/s 0.15,
    1 m/s and faster (vx, vy together) 0.2; standing and the other joints sigma."""
    joints = ["left_knee_joint", "waist_yaw_joint", "right_ankle_roll_joint"]
    cfg = MPPIConfig(num_samples=8, horizon=0.02, num_knots=2, sigma=0.2, walk_leg_sigma=0.1, walk_leg_full_speed=1.0)
    planner = KnotMPPI(cfg, ScriptedBackend(8, 10), joints, RANGE, SUM)
    commands = torch.tensor([[0.5, 0, 0], [0, 0, 0.5], [0.75, 0, 0], [1.0, 0, 0], [0.8, 0.8, 0], [0, 0, 0]])
    legs = planner.noise_factors(commands)[:, [0, 2]]
    torch.testing.assert_close(legs, torch.tensor([0.5, 0.5, 0.75, 1, 1, 1])[:, None].expand(6, 2))
    torch.testing.assert_close(planner.noise_factors(commands)[:, 1], torch.ones(6))
    pushed = planner.noise_factors(commands, torch.ones(6, dtype=torch.bool))
    torch.testing.assert_close(pushed, torch.ones(6, 3))


def test_walk_leg_full_speed_needs_a_positive_speed_and_does_nothing_without_walk_leg_sigma():
    with pytest.raises(ValueError, match="walk_leg_full_speed must be a finite speed > 0"):
        MPPIConfig(walk_leg_sigma=0.1, walk_leg_full_speed=0.0)
    cfg = MPPIConfig(num_samples=8, horizon=0.02, num_knots=2, walk_leg_sigma=None)  # off: no factors at any speed
    planner = KnotMPPI(cfg, ScriptedBackend(8, 10), ["left_knee_joint", "waist_yaw_joint", "right_ankle_roll_joint"],
                       RANGE, SUM)
    assert planner.noise_factors(torch.tensor([[0.5, 0.0, 0.0]])) is None


def test_mirrored_noise_comes_in_pairs_that_cancel_where_the_cost_is_symmetric():
    """noise 'mirrored': samples 1..N-1 are +e/-e pairs, so a cost blind to the sign of the perturbation (here
    |q|^2 around the mean) gives no update at all; independent noise leaves a random jitter there."""
    symmetric = lambda r, ctx: (r.qpos ** 2).sum(dim=(1, 2))  # noqa: E731
    mirrored = _planner(N=9, noise="mirrored", temperature=0.1, cost=symmetric)
    eps = mirrored.sampler(torch.zeros(2, 3))
    assert torch.all(eps[0] == 0) and torch.equal(eps[1:5], -eps[5:9]) and eps[1:].std() > 0.1
    torch.testing.assert_close(mirrored.plan(STATE, torch.zeros(2, 3)).knots, torch.zeros(2, 3), atol=1e-6, rtol=0)
    independent = _planner(N=9, noise="independent", temperature=0.1, cost=symmetric)
    assert independent.plan(STATE, torch.zeros(2, 3)).knots.abs().max() > 0.02
    assert _planner(N=8, noise="mirrored").sampler(torch.zeros(2, 3)).shape == (8, 2, 3)  # even N: one unpaired


def test_update_moves_toward_low_cost():
    planner = _planner(temperature=1.0, iterations=4, cost=lambda r, ctx: ((r.qpos - 0.5) ** 2).sum(dim=(1, 2)))
    plan = planner.plan(STATE, torch.zeros(2, 3))
    assert torch.all(plan.knots > 0.1)  # pulled toward 0.5 on every joint and knot
    assert 1.0 < plan.ess < 64


def test_uniform_weights_give_mean_of_noise():
    planner = _planner(temperature=1e9)
    mean = torch.zeros(2, 3)
    planner.generator.manual_seed(5)
    eps = planner.sampler(mean)
    planner.generator.manual_seed(5)
    plan = planner.plan(STATE, mean)
    torch.testing.assert_close(plan.knots, eps.mean(0))
    assert plan.ess == pytest.approx(64, rel=1e-4)


def test_all_diverged_returns_prior_and_counts():
    planner = _planner(N=8, nan_rows=list(range(8)))
    mean = torch.full((2, 3), 0.25)
    plan = planner.plan(STATE, mean)
    assert plan.all_diverged and torch.equal(plan.knots, mean)
    assert planner.stats.all_diverged_events == 1 and planner.stats.diverged_rollouts == 8


def test_some_diverged_do_not_poison_update():
    planner = _planner(N=16, nan_rows=[3, 7])
    plan = planner.plan(STATE, torch.zeros(2, 3))
    assert torch.all(torch.isfinite(plan.knots)) and plan.num_diverged == 2
    assert torch.isinf(plan.costs[3]) and torch.isinf(plan.costs[7])


def test_plan_is_time_stamped_and_held_past_its_horizon():
    plan = Plan(1.0, torch.tensor([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]]), torch.tensor([0.0, 0.02]), "linear",
                np.zeros(3, np.float32))
    table = plan.targets(1.0, 0.002, 12)
    np.testing.assert_allclose(table[5], [0.5, 1.0, 1.5], rtol=1e-6)
    np.testing.assert_allclose(table[11], [1.0, 2.0, 3.0])  # held past the last knot


def test_targets_table_matches_shifted_knots():
    """The world's per-step table (cached host matrices) agrees with the warm start's shifted knots."""
    gen = torch.Generator().manual_seed(0)
    plan = Plan(0.314, torch.randn(3, 4, generator=gen), torch.tensor([0.0, 0.01, 0.02]), "cubic",
                np.zeros(4, np.float32))
    table = plan.targets(0.316, 0.002, 12)
    shifted = plan.shifted_knots(0.316)
    np.testing.assert_allclose(table[0], shifted[0].numpy(), rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(table[5], shifted[1].numpy(), rtol=1e-6, atol=1e-7)


def test_cost_context_carries_prior_targets_and_command():
    seen = {}

    def cost(rollout, ctx):
        seen.update(prior=ctx.prior_targets.clone(), command=ctx.command.clone(), start=ctx.start_qpos.clone())
        return rollout.qpos.sum(dim=(1, 2))

    planner = _planner(cost=cost)
    planner.reset(np.array([1.0, 2.0, 3.0]))
    prior = torch.tensor([[0.1, 0.2, 0.3]] * 2)
    planner.plan(STATE, torch.zeros(2, 3), prior, command=(0.5, 0.0, 0.25))
    torch.testing.assert_close(seen["prior"], prior[0].expand(10, 3))
    torch.testing.assert_close(seen["command"], torch.tensor([0.5, 0.0, 0.25]))
    torch.testing.assert_close(seen["start"], torch.tensor([1.0, 2.0, 3.0]))


def test_wrong_knot_shape_is_refused():
    with pytest.raises(ValueError, match="knots x channels"):
        _planner().plan(STATE, torch.zeros(3, 3))
    with pytest.raises(ValueError, match="drift must be"):
        _planner().plan(STATE, torch.zeros(2, 3), drift=(0.1, 0.0, 0.0))


def test_spread_temperature_is_scale_free():
    costs = torch.tensor([0.0, 1.0, 2.0, 4.0])
    w = importance_weights(costs, 0.5, mode="spread")
    torch.testing.assert_close(w, importance_weights(1000.0 * costs + 7.0, 0.5, mode="spread"))
    expected = importance_weights(costs, 0.5 * float(costs.std(unbiased=False)))
    torch.testing.assert_close(w, expected)
    with pytest.raises(ValueError, match="temperature_mode"):
        MPPIConfig(temperature_mode="auto")


def test_adaptive_sigma_shrinks_where_the_weights_turn_greedy():
    """ess_target: a cost spread far above the temperature (ESS -> 1) shrinks sigma, within [0.1, 1] x sigma;
    equal costs (ESS = N) leave it at the configured sigma."""
    steep = _planner(temperature=1e-6, ess_target=0.25, cost=lambda r, ctx: 1e3 * r.qpos.sum(dim=(1, 2)))
    for _ in range(30):
        plan = steep.plan(STATE, torch.zeros(2, 3))
    assert plan.ess < 16 and steep.stats.sigma_scale[-1] < 0.5 and steep.stats.sigma_scale[-1] >= 0.1
    assert steep.stats.sigma_scale[0] < 1.0 and steep.stats.sigma_scale[-1] < steep.stats.sigma_scale[0]
    flat = _planner(temperature=1.0, ess_target=0.25, cost=lambda r, ctx: torch.zeros(r.qpos.shape[0]))
    for _ in range(5):
        flat.plan(STATE, torch.zeros(2, 3))
    assert flat.stats.sigma_scale == [1.0] * 5
    steep.reset(np.zeros(3))
    assert float(steep.sampler.scale) == 1.0  # a new episode starts from the configured sigma
