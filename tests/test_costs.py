import math

import pytest
import torch

from rgb_warp.backends.base import Rollout
from rgb_warp.config import TaskConfig
from rgb_warp.costs import COST_TERMS, TASK_SATURATION, CostContext, CostTerm, TaskCost, saturated
from rgb_warp.schedules import PiecewiseLinear
from rgb_warp.tasks import SQUAT_REFERENCE, get_task


def _ctx(start=None, command=(0.0, 0.0, 0.0), prior=None, kp=None, kd=None, limit=None, T=3):
    z = torch.zeros(29)
    return CostContext(torch.zeros(36) if start is None else start, torch.tensor(command),
                       torch.zeros(T, 29) if prior is None else prior, z if kp is None else kp,
                       z if kd is None else kd, torch.full((29,), torch.inf) if limit is None else limit,
                       torch.zeros(2))


def _rollout(N=2, T=3):
    qpos = torch.zeros(N, T, 36)
    qpos[..., 3] = 1.0
    qvel = torch.zeros(N, T, 35)
    return Rollout(qpos, qvel, torch.zeros(N, T, 29), torch.tensor([1.0, 1.002, 1.004]), qpos[0, 0].clone(),
                   qvel[0, 0].clone())


def _yaw_quat(yaw):
    return torch.tensor([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _huber(error, scale=TASK_SATURATION):
    return 2 * scale**2 * (math.sqrt(1 + (error / scale) ** 2) - 1)


def test_straight_walk_terms_by_hand():
    r = _rollout()
    start = r.qpos0.clone()
    start[1] = 0.1
    r.qpos[0, :, 1] = torch.tensor([0.1, 0.2, 0.4])
    r.qpos[1, :, 3:7] = _yaw_quat(0.3)
    S = get_task("straight_walk").cost()(r, _ctx(start))
    lateral = 25 * (_huber(0.0) + _huber(0.1) + _huber(0.3))
    assert S[0].item() == pytest.approx(lateral, rel=1e-5)
    assert S[1].item() == pytest.approx(25 * 3 * _huber(0.1) + 25 * 3 * _huber(0.3), rel=1e-5)


def test_saturated_errors_keep_their_precision_in_float32():
    """Near the reference the float32 cost keeps the float64 value's precision: errors of 0.01-0.1 mm still order
    the samples (the form sqrt(1 + x) - 1 rounded them to 0 or to steps of their size)."""
    error = torch.tensor([1e-5, 3e-5, 1e-4, 1e-3, 0.05, 0.3, 5.0], dtype=torch.float64)
    exact = 2 * 0.1**2 * (torch.sqrt(1 + error**2 / 0.1**2) - 1)  # the textbook form, float64: exact enough here
    torch.testing.assert_close(saturated(error.float() ** 2, 0.1).double(), exact, rtol=1e-6, atol=0.0)


def test_task_errors_saturate_beyond_their_scale():
    """Quadratic well within the scale, linear (2 s |e|) far beyond it, monotone; None: the plain square. The
    lateral and heading terms saturate at TASK_SATURATION by default; a bad scale is refused when built."""
    error = torch.tensor([0.0, 0.001, 0.01, 0.1, 1.0, 10.0], dtype=torch.float64)
    cost = saturated(error**2, 0.1)
    torch.testing.assert_close(cost[:3], error[:3] ** 2, rtol=3e-3, atol=1e-12)  # c (1 - c / 4 s^2 + ...)
    assert cost[-1].item() == pytest.approx(2 * 0.1 * 10.0, rel=0.01)
    assert (cost.diff() > 0).all() and (cost <= error**2).all()
    assert torch.equal(saturated(error**2, None), error**2)
    r = _rollout(N=1, T=3)
    r.qpos[0, :, 1] = 1.0
    plain = CostTerm("lateral_position", 1.0, {"saturation": None}).evaluate(r, _ctx())
    torch.testing.assert_close(plain, torch.ones(1, 3))
    torch.testing.assert_close(CostTerm("lateral_position", 1.0).evaluate(r, _ctx()),
                               torch.full((1, 3), _huber(1.0)))
    r.qpos[0, :, 3:7] = _yaw_quat(1.5)
    torch.testing.assert_close(CostTerm("heading", 1.0, {"saturation": 0.2}).evaluate(r, _ctx()),
                               torch.full((1, 3), _huber(1.5, 0.2)))
    walk = TaskConfig(cost_params=("heading.saturation=none",)).build("straight_walk")  # the CLI's way off
    assert walk.param("heading", "saturation", "unset") is None  # set to None, not left unset
    for term in ("lateral_position", "heading"):
        for bad in (0.0, -0.1, math.inf, "big", True):
            with pytest.raises(ValueError, match="saturation must be"):
                CostTerm(term, 1.0, {"saturation": bad})


def test_lateral_error_is_taken_ahead_at_the_drift():
    """drift_lookahead T: the lateral error is y + T x the context's average lateral velocity - y_des, per rollout
    of a batch of episodes; 0: the plain error; a context without a drift or a bad T is refused."""
    r = _rollout(N=2, T=3)
    r.qpos[:, :, 1] = 0.1
    ctx = _ctx()
    ctx.drift = torch.tensor([[0.0, 0.2], [0.3, -0.2]])  # [N, 2] world-frame (vx, vy), one row per rollout
    term = lambda T: CostTerm("lateral_position", 1.0, {"saturation": None, "drift_lookahead": T})
    torch.testing.assert_close(term(0.5).evaluate(r, ctx), torch.tensor([[0.2**2] * 3, [0.0] * 3]))
    torch.testing.assert_close(term(0.0).evaluate(r, ctx), torch.full((2, 3), 0.1**2))
    ctx.drift = None
    torch.testing.assert_close(term(0.0).evaluate(r, ctx), torch.full((2, 3), 0.1**2))
    with pytest.raises(ValueError, match="drift velocity"):
        term(0.5).evaluate(r, ctx)
    for bad in (-0.1, math.inf, "long", True):
        with pytest.raises(ValueError, match="drift_lookahead must be"):
            term(bad)


def test_bad_heading_parameters_are_refused():
    """The line guidance's lookahead, deadband and max_angle: numbers in range, never a bool (True is 1 to
    Python), nan or inf; the term builds with good ones."""
    term = lambda **params: CostTerm("heading", 1.0, params)
    term(lookahead=0.5, deadband=0.2, max_angle=0.3)
    for name, bad in [("lookahead", 0.0), ("lookahead", math.inf), ("lookahead", True), ("deadband", -0.1),
                      ("deadband", math.nan), ("deadband", False), ("max_angle", 2.0), ("max_angle", True)]:
        with pytest.raises(ValueError, match=f"{name} must be"):
            term(**{name: bad})


def test_heading_wraps():
    r = _rollout(N=1, T=3)
    r.qpos[0, :, 3:7] = _yaw_quat(math.pi - 0.1)
    per_step = COST_TERMS["heading"](r, _ctx(), yaw_des=-math.pi + 0.1, saturation=None)
    torch.testing.assert_close(per_step, torch.full((1, 3), 0.2**2), atol=1e-5, rtol=0)


def test_heading_sees_a_yaw_rate_beyond_max_rate():
    """With max_rate the heading term adds rate_weight x (|w_z - wz| - max_rate)^2 (w_z the pelvis' world yaw rate, wz
    the command's); within max_rate of the command, or off (None), it is the heading cost alone."""
    r = _rollout(N=3, T=3)
    r.qvel[0, :, 5] = 1.5  # upright: the body z axis is the world's
    r.qvel[1, :, 5] = 0.4  # within max_rate
    r.qpos[2, :, 3:7] = torch.tensor([math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0])  # rolled 90 deg:
    r.qvel[2, :, 4] = -1.5  # the body y axis is the world z axis
    term = CostTerm("heading", 1.0, {"max_rate": 0.5, "rate_weight": 0.1, "saturation": None})
    expected = torch.tensor([[0.1 * 1.0**2] * 3, [0.0] * 3, [0.1 * 1.0**2] * 3])  # the roll turns no yaw
    torch.testing.assert_close(term.evaluate(r, _ctx()), expected, atol=1e-6, rtol=0)
    turning = term.evaluate(r, _ctx(command=(1.0, 0.0, 1.5)))  # commanded to turn at 1.5 rad/s
    torch.testing.assert_close(turning[0], torch.zeros(3), atol=1e-6, rtol=0)
    torch.testing.assert_close(turning[1], torch.full((3,), 0.1 * 0.6**2), atol=1e-6, rtol=0)  # 1.1 rad/s short
    off = CostTerm("heading", 1.0, {"max_rate": None, "saturation": None})
    torch.testing.assert_close(off.evaluate(r, _ctx())[:2], torch.zeros(2, 3), atol=0, rtol=0)
    for bad in ({"max_rate": -0.1}, {"max_rate": math.inf}, {"max_rate": True}, {"rate_weight": -1.0},
                {"rate_weight": math.nan}):
        with pytest.raises(ValueError, match="max_rate|rate_weight"):
            CostTerm("heading", 1.0, bad)


def test_heading_yaw_rate_after_a_push_only_while_the_robot_recovers():
    """rate_after_push: the yaw-rate penalty only while CostContext.pushed (one flag, or one per rollout);
    unpushed the cost is the heading cost alone, bit for bit."""
    r = _rollout(N=2, T=3)
    r.qvel[:, :, 5] = 1.5
    term = CostTerm("heading", 1.0, {"max_rate": 0.5, "rate_weight": 0.1, "rate_after_push": True, "saturation": None})
    plain = CostTerm("heading", 1.0, {"saturation": None})
    ctx = _ctx()
    for flag, penalty in ((0.0, 0.0), (1.0, 0.1)):
        ctx.pushed = torch.tensor([flag])
        torch.testing.assert_close(term.evaluate(r, ctx), plain.evaluate(r, ctx) + penalty, atol=1e-6, rtol=0)
    ctx.pushed = torch.tensor([[0.0], [1.0]])  # a batch: per rollout
    torch.testing.assert_close(term.evaluate(r, ctx)[:, 0], torch.tensor([0.0, 0.1]), atol=1e-6, rtol=0)
    ctx.pushed = torch.tensor([0.0])
    assert torch.equal(term.evaluate(r, ctx), plain.evaluate(r, ctx))
    ctx.pushed = None
    with pytest.raises(ValueError, match="rate_after_push needs"):
        term.evaluate(r, ctx)
    with pytest.raises(ValueError, match="rate_after_push must be True or False"):
        CostTerm("heading", 1.0, {"max_rate": 0.5, "rate_after_push": "yes"})


def test_heading_points_back_to_the_line_beyond_the_deadband():
    r = _rollout(N=1, T=3)
    term = CostTerm("heading", 1.0, {"lookahead": 0.5, "deadband": 0.1, "saturation": None})
    r.qpos0[1] = 0.05  # within the deadband: the plain heading cost (reference 0)
    r.qpos[0, :, 3:7] = _yaw_quat(-0.2)
    torch.testing.assert_close(term.evaluate(r, _ctx()), torch.full((1, 3), 0.2**2), atol=1e-6, rtol=0)
    r.qpos0[1] = 0.4  # 0.3 m beyond it, to the left: head right, atan(0.3 / 0.5)
    torch.testing.assert_close(term.evaluate(r, _ctx()), torch.full((1, 3), (math.atan(0.6) - 0.2) ** 2),
                               atol=1e-6, rtol=0)
    lane = CostTerm("heading", 1.0, {"lookahead": 0.5, "deadband": 0.1, "y_line": PiecewiseLinear((0, 2), (0, 2)),
                                     "saturation": None})
    r.qpos[0, :, 3:7] = _yaw_quat(0.0)  # the line at y = t (1.0 .. 1.004): 0.6 m to the robot's right -> head left
    expected = torch.atan((torch.tensor([1.0, 1.002, 1.004]) - 0.4 - 0.1) / 0.5) ** 2
    torch.testing.assert_close(lane.evaluate(r, _ctx())[0], expected, atol=1e-6, rtol=0)
    clamped = CostTerm("heading", 1.0, {"lookahead": 0.5, "deadband": 0.1, "max_angle": 0.3, "saturation": None})
    torch.testing.assert_close(clamped.evaluate(r, _ctx()), torch.full((1, 3), 0.3**2), atol=1e-6, rtol=0)
    for bad in ({"lookahead": 0.0}, {"lookahead": -1.0}, {"lookahead": 0.5, "deadband": -0.1}, {"max_angle": 0.0}):
        with pytest.raises(ValueError, match="lookahead|deadband|max_angle"):
            CostTerm("heading", 1.0, bad)


def test_base_height_tracks_time_reference():
    r = _rollout(N=1)
    r.time = torch.tensor([1.0, 2.0, 3.0])
    r.qpos[0, :, 2] = 0.76
    per_step = CostTerm("base_height", 1.0, {"z_des": SQUAT_REFERENCE}).evaluate(r, _ctx())
    z_des = torch.tensor([0.76, 0.735, 0.71])
    torch.testing.assert_close(per_step[0], (0.76 - z_des) ** 2)
    S = get_task("squat").cost()(r, _ctx())
    assert S.item() == pytest.approx(100 * float(((0.76 - z_des) ** 2).sum()), rel=1e-5)


def test_regularisers_and_terminal():
    r = _rollout(N=1)
    r.targets[0, :, 0] = 2.0
    prior = torch.zeros(3, 29)
    prior[:, 0] = 1.0
    assert COST_TERMS["prior_distance"](r, _ctx(prior=prior)).sum().item() == pytest.approx(3.0)
    ctx = _ctx(kp=torch.full((29,), 100.0), limit=torch.full((29,), 150.0))
    tau_excess = COST_TERMS["torque_limit"](r, ctx, margin=0.9)
    torch.testing.assert_close(tau_excess[0], torch.full((3,), (200.0 - 135.0) ** 2))
    r.qpos[0, :, 1] = torch.tensor([1.0, 2.0, 3.0])
    terminal = TaskCost([CostTerm("lateral_position", 2.0, {"y_des": 0.0, "saturation": None}, terminal=True)])
    assert terminal(r, _ctx()).item() == pytest.approx(2 * 9.0)


def test_empty_and_invalid_terms():
    assert TaskCost().empty and TaskCost.from_spec({"heading": 0.0}).empty
    with pytest.raises(ValueError, match="unknown cost term"):
        TaskCost.from_spec({"foot_clearance": 1.0})
    with pytest.raises(ValueError, match="weight must be"):
        CostTerm("heading", -1.0)
    with pytest.raises(ValueError, match="has no parameter"):  # a typo in a parameter is refused, not ignored
        TaskCost.from_spec({"lateral_position": {"weight": 1.0, "ydes": 0.3}})
    with pytest.raises(ValueError, match="needs parameter"):  # a required input missing: refused at build
        TaskCost.from_spec({"base_height": 100.0})


def test_velocity_tracking_in_heading_frame():
    r = _rollout(N=1, T=1)
    r.qpos[0, 0, 3:7] = _yaw_quat(math.pi / 2)  # facing +y
    r.qvel[0, 0, 0:2] = torch.tensor([0.1, 0.8])  # world velocity: mostly forward for this heading
    per_step = COST_TERMS["velocity_tracking"](r, _ctx(command=(1.0, 0.0, 0.0)))  # the prior's command
    # heading frame: forward 0.8, lateral -0.1
    assert per_step.item() == pytest.approx((0.8 - 1.0) ** 2 + 0.1**2, rel=1e-5)
    explicit = COST_TERMS["velocity_tracking"](r, _ctx(), command=(1.0, 0.0, 0.0))
    assert explicit.item() == pytest.approx(per_step.item())
    term = CostTerm("velocity_tracking", 1.0, {"command": (1.0, 0.0)})  # a task's parameter: one tensor, reused
    assert term.evaluate(r, _ctx()).item() == pytest.approx(per_step.item())
    assert term.evaluate(r, _ctx()).item() == pytest.approx(per_step.item()) and len(term._tensors) == 1


def test_time_varying_reference_for_any_parameter():
    """A PiecewiseLinear parameter is evaluated at the rollout's times: a lane change's y_des(t)."""
    r = _rollout(N=1)
    r.time = torch.tensor([0.0, 1.0, 2.0])
    y_des = PiecewiseLinear((0.0, 2.0), (0.0, 0.4))
    per_step = CostTerm("lateral_position", 1.0, {"y_des": y_des, "saturation": None}).evaluate(r, _ctx())
    torch.testing.assert_close(per_step[0], torch.tensor([0.0, 0.2, 0.4]) ** 2)


def test_running_cost_is_per_paper_step_at_any_rollout_dt():
    """The same linear drift sampled by 10 steps of 0.002 s or 5 of 0.004 s: about the same S (Riemann sums)."""
    cost = TaskCost.from_spec({"lateral_position": {"weight": 25.0, "saturation": None}})
    totals = {}
    for dt, T in ((0.002, 10), (0.004, 5)):
        times = dt * torch.arange(1, T + 1)
        qpos = torch.zeros(1, T, 36)
        qpos[..., 3] = 1.0
        qpos[0, :, 1] = 2.0 * times  # y drifts at 2 m/s
        r = Rollout(qpos, torch.zeros(1, T, 35), torch.zeros(1, T, 29), times, qpos[0, 0] * 0, torch.zeros(35),
                    dt=dt)
        totals[dt] = float(cost(r, _ctx(T=T))[0])
    # right Riemann sums of 25 y(t)^2 per 0.002 s: 0.154 and 0.176 (without the step weight dt 0.004 gave 0.088)
    assert totals[0.002] == pytest.approx(0.154, rel=1e-4) and totals[0.004] == pytest.approx(0.176, rel=1e-4)


def test_fall_penalty_sees_low_or_tilted_pelvis():
    r = _rollout(N=3, T=3)
    r.qpos[..., 2] = 0.75
    r.qpos[1, 2, 2] = 0.4  # sunk at the last step
    tilt = 0.8  # rad about x, beyond the default 0.6
    r.qpos[2, 1:, 3:7] = torch.tensor([math.cos(tilt / 2), math.sin(tilt / 2), 0.0, 0.0])
    per_step = COST_TERMS["fall"](r, _ctx())
    torch.testing.assert_close(per_step, torch.tensor([[0.0, 0, 0], [0, 0, 1], [0, 1, 1]]))
    S = get_task("fast_walk").cost()(r, _ctx(command=(1.0, 0.0, 0.0)))  # terminal: the last state only
    assert S[1] - S[0] == pytest.approx(100.0, rel=1e-4) and S[2] - S[0] == pytest.approx(100.0, rel=1e-4)
