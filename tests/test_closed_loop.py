"""Short closed loops in plain MuJoCo: determinism, pure-RL equivalence, and RGB steering where RL drifts."""
import gc
import math
import sys

import mujoco
import numpy as np
import pytest
import torch

from rgb_warp.config import LoopConfig
from rgb_warp.controllers.sync import ReplanSchedule, SyncRGB
from rgb_warp.factory import make_controller
from rgb_warp.geometry import yaw_of
from rgb_warp.loop import perturbed_start, run_episode
from rgb_warp.metrics import episode_metrics, planner_metrics
from rgb_warp.mppi import LEG_JOINT_WORDS, MPPIConfig
from rgb_warp.tasks import get_task

WALK = get_task("straight_walk")
ASYNC = LoopConfig(mode="async", planner_threads=1)


def test_rl_episode_is_deterministic_and_seeded(setup):
    runs = [run_episode(setup.world, make_controller(setup, WALK, "rl"), 1.0, seed=s) for s in (3, 3, 4)]
    np.testing.assert_array_equal(runs[0].base_pos, runs[1].base_pos)
    assert not np.allclose(runs[0].base_pos[-1], runs[2].base_pos[-1])


def test_rl_walks_two_seconds(setup):
    traj = run_episode(setup.world, make_controller(setup, WALK, "rl"), 2.0, seed=0)
    m = episode_metrics(traj, WALK)
    assert not m["fell"] and m["final_x"] > 0.8 and 0.70 < m["mean_height"] < 0.80


def test_rgb_without_cost_terms_is_pure_rl(setup):
    rgb = make_controller(setup, WALK.with_(costs={}), "rgb", MPPIConfig(num_samples=4), backend="mujoco")
    a = run_episode(setup.world, rgb, 0.5, seed=1)
    b = run_episode(setup.world, make_controller(setup, WALK, "rl"), 0.5, seed=1)
    np.testing.assert_array_equal(a.q_des, b.q_des)
    assert rgb.planner.stats.plans == 0


@pytest.mark.slow
def test_rgb_steers_back_where_rl_drifts(setup):
    """From a 5° heading offset, RL walks on along the wrong heading and drifts sideways; RGB turns back."""
    start = perturbed_start(setup.world, 0, 0.0)
    yaw = math.radians(5.0)
    start.qpos[3:7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    mujoco.mj_forward(setup.world, start)
    result = {}
    for kind in ("rl", "rgb"):
        ctrl = make_controller(setup, WALK, kind, MPPIConfig(num_samples=32), backend="mujoco")
        traj = run_episode(setup.world, ctrl, 3.0, initial=start)
        last = traj.time >= traj.time[-1] - 1.0  # one gait period: the sway averages out
        lateral_error = np.mean(np.abs(traj.base_pos[last, 1] - start.qpos[1]))
        result[kind] = (abs(math.degrees(yaw_of(traj.base_quat[-1]))), lateral_error)
    (rl_yaw, rl_lateral), (rgb_yaw, rgb_lateral) = result["rl"], result["rgb"]
    assert rl_yaw > 4.0 and rgb_yaw < 1.0
    assert rgb_lateral < 0.5 * rl_lateral


def test_async_mode_plans_beside_a_real_time_world(setup):
    switch_interval, torch_threads = sys.getswitchinterval(), torch.get_num_threads()
    ctrl = make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=8), backend="mujoco", loop=ASYNC)
    traj = run_episode(setup.world, ctrl, 0.5, seed=0, realtime=True)
    assert ctrl.planner.stats.plans > 3 and len(ctrl.stats.staleness) > 0
    assert traj.real_time_factor < 1.2  # paced by the wall clock, not faster
    assert ctrl.running_threads == 0  # the loop stopped the planner thread
    assert sys.getswitchinterval() == switch_interval  # and gave the GIL switch interval back
    assert torch.get_num_threads() == torch_threads  # and torch's CPU threads
    assert gc.get_freeze_count() == 0  # and the frozen setup objects


def test_async_episode_runs_torch_on_one_cpu_thread(setup):
    ctrl = make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=4), backend="mujoco", loop=ASYNC)
    data = mujoco.MjData(setup.world)
    mujoco.mj_resetData(setup.world, data)
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        ctrl.reset(data)
        assert torch.get_num_threads() == 1 and gc.get_freeze_count() > 0
        ctrl.end_episode()
        assert torch.get_num_threads() == 2 and gc.get_freeze_count() == 0
    finally:
        ctrl.close()
        torch.set_num_threads(before)


def test_async_planner_failure_is_raised(setup):
    ctrl = make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=8), backend="mujoco", loop=ASYNC)

    plan, calls = ctrl.planner.plan, []

    def broken(*args, **kwargs):  # the priming plan (before the world starts) works, the thread's first fails
        calls.append(1)
        if len(calls) > 1:
            raise RuntimeError("backend exploded")
        return plan(*args, **kwargs)

    ctrl.planner.plan = broken
    with pytest.raises(RuntimeError, match="planner thread failed"):
        run_episode(setup.world, ctrl, 1.0, seed=0, realtime=True)


def test_async_planner_threads_share_the_work(setup):
    ctrl = make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=8), backend="mujoco",
                           loop=LoopConfig(mode="async", planner_threads=2))
    run_episode(setup.world, ctrl, 0.5, seed=0, realtime=True)
    planners = ctrl.planners
    assert len(planners) == 2 and planners[0].generator.initial_seed() != planners[1].generator.initial_seed()
    assert all(p.stats.plans > 0 for p in planners)  # both threads planned
    assert ctrl.planner_stats().plans == sum(p.stats.plans for p in planners)
    assert len(ctrl.stats.plan_done_wall) + ctrl.stats.superseded_plans == ctrl.planner_stats().plans
    assert ctrl.running_threads == 0
    # delay compensation (the default): after the first plans, each starts from a state predicted over the recent
    # plans' mean delay, in whole world steps
    delays = np.array(ctrl.stats.predicted_delays)
    assert len(ctrl.stats.plan_delays) == len(ctrl.stats.plan_done_wall) and min(ctrl.stats.plan_delays) > 0
    assert len(delays) > 0 and delays.min() > 0
    np.testing.assert_allclose(delays / setup.world.opt.timestep, np.round(delays / setup.world.opt.timestep),
                               atol=1e-6)


def test_async_without_delay_compensation_plans_from_the_newest_state(setup):
    ctrl = make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=8), backend="mujoco",
                           loop=LoopConfig(mode="async", delay_compensation=False))
    run_episode(setup.world, ctrl, 0.3, seed=0, realtime=True)
    assert ctrl.stats.plan_done_wall and not ctrl.stats.predicted_delays
    assert ctrl.predictors is None


def test_planner_threads_need_async_mode(setup):
    with pytest.raises(ValueError, match="planner_threads"):
        make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=4), backend="mujoco",
                        loop=LoopConfig(mode="sync", planner_threads=2))
    with pytest.raises(ValueError, match="planner_threads"):  # auto mode is sync on this CPU
        make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=4), backend="mujoco",
                        loop=LoopConfig(planner_threads=2))


def test_plan_delay_applies_each_plan_that_long_after_its_state(setup):
    """plan_delay (without delay compensation): the world executes the prior alone until the first plan takes
    effect, every applied plan is at least the delay old, the next plan starts only once the last took effect, and
    the executed targets differ from a run without the delay (same seed)."""
    delay, dt = 0.006, setup.world.opt.timestep
    runs = {}
    for d in (0.0, delay):
        ctrl = make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=4), backend="mujoco",
                               loop=LoopConfig(mode="sync", plan_delay=d, delay_compensation=False))
        traj = run_episode(setup.world, ctrl, 0.1, seed=0)
        runs[d] = (ctrl, traj)
    ctrl, traj = runs[delay]
    rl = run_episode(setup.world, make_controller(setup, WALK, "rl"), 0.1, seed=0)
    first = int(round(delay / dt))
    np.testing.assert_array_equal(traj.q_des[:first], rl.q_des[:first])  # no plan yet: the prior alone
    assert not np.array_equal(traj.q_des[first], rl.q_des[first])
    assert min(ctrl.stats.staleness) >= delay - 1e-9
    assert np.diff(ctrl.stats.plan_times).min() >= delay - 1e-9  # one planner: back to back at most
    assert len(ctrl.stats.plan_times) < len(runs[0.0][0].stats.plan_times)
    assert not np.array_equal(traj.q_des, runs[0.0][1].q_des)


def test_plan_delay_with_two_planners_keeps_two_plans_on_their_way(setup):
    delay, counts = 0.006, {}
    for planners in (1, 2):
        ctrl = make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=4), backend="mujoco",
                               loop=LoopConfig(mode="sync", plan_delay=delay, planner_threads=planners,
                                               delay_compensation=False))
        run_episode(setup.world, ctrl, 0.1, seed=0)
        counts[planners] = len(ctrl.stats.plan_times)
        assert min(ctrl.stats.staleness) >= delay - 1e-9
    starts = np.array(ctrl.stats.plan_times)
    assert (np.diff(starts) < delay - 1e-9).any()  # a plan started while the one before was on its way
    assert (starts[2:] - starts[:-2]).min() >= delay - 1e-9  # never three at once
    assert counts[2] > counts[1]
    with pytest.raises(ValueError, match="planners .plans on their way at once. must be 1"):
        SyncRGB(ctrl.prior, ctrl.planner, True, planners=2)  # no delay: nothing is on its way


def test_delay_compensation_plans_from_the_state_the_world_reaches(setup):
    """With a plan delay, each plan starts from the world's state predicted for the step it takes effect at, with
    the prior's target there: in a world without pushes exactly the state the world reaches and the target its
    prior gives (also where the prior steps during the delay); and it is applied from its start on (staleness 0)."""
    delay, dt = 0.007, setup.world.opt.timestep
    ctrl = make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=4), backend="mujoco",
                           loop=LoopConfig(mode="sync", plan_delay=delay))
    starts = []
    plan = ctrl.planner.plan
    ctrl.planner.plan = lambda state, *args, **kwargs: starts.append((state, kwargs["prior_step"])) or \
        plan(state, *args, **kwargs)
    traj = run_episode(setup.world, ctrl, 0.2, seed=0)
    rl = run_episode(setup.world, make_controller(setup, WALK, "rl"), 0.2, seed=0)
    steps, decimation = math.ceil(delay / dt - 1e-9), ctrl.prior.decimation
    straddled = 0
    starts = [(s, g) for s, g in starts if s.time <= traj.time[-1]]  # the last may take effect after the episode
    for state, generation in starts:
        i = int(np.flatnonzero(np.isclose(traj.time, state.time, atol=1e-9, rtol=0))[0])
        np.testing.assert_array_equal(state.qpos, traj.qpos[i])
        assert generation == i // decimation + 1  # the prior's target at step i (its first step is step 0)
        straddled += any(k % decimation == 0 for k in range(i - steps + 1, i + 1))
    assert len(starts) > 10 and straddled > 3  # some plans saw the prior step before they took effect
    assert min(ctrl.stats.staleness) == pytest.approx(0.0, abs=1e-9)
    assert max(ctrl.stats.staleness) < delay
    assert not np.array_equal(traj.q_des, rl.q_des)


def test_plan_delay_is_validated(setup):
    for bad in (-0.001, math.inf, math.nan):
        with pytest.raises(ValueError, match="plan_delay must be"):
            LoopConfig(mode="sync", plan_delay=bad)
    with pytest.raises(ValueError, match="not shorter than the planner's horizon"):
        make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=4), backend="mujoco",
                        loop=LoopConfig(mode="sync", plan_delay=0.02))
    with pytest.raises(ValueError, match="plan_delay simulates"):
        LoopConfig(mode="async", plan_delay=0.005)
    with pytest.raises(ValueError, match="batched engine does not simulate"):
        LoopConfig(mode="sync", engine="batched", plan_delay=0.005)
    with pytest.raises(ValueError, match="delay_compensation must be"):
        LoopConfig(delay_compensation="yes")
    with pytest.raises(ValueError, match="delay compensation is not built for the prior-in-the-loop mode"):
        make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=4, horizon=0.04, prior_in_loop=True),
                        backend="mujoco", loop=LoopConfig(mode="sync", delay_compensation=True))


def test_warm_start_only_from_a_plan_of_the_same_prior_target(setup):
    """A plan refining an older prior target must not seed the next plan (the prior moved at 50 Hz)."""
    ctrl = make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=4), backend="mujoco")
    data = perturbed_start(setup.world, 0, 0.0)
    ctrl.reset(data)
    ctrl.act(data)  # the prior's first target and a plan refining it
    prior = torch.zeros(2, setup.world.nu)
    generation = ctrl.prior.generation
    walking = np.array([1.0, 0.0, 0.0])
    assert not torch.equal(ctrl.mean_knots(data.time, prior, generation, walking), prior)  # the plan, shifted
    assert torch.equal(ctrl.mean_knots(data.time, prior, generation + 1, walking), prior)


def _after_the_first_plan(setup, config):
    """A walk's controller after its first step and plan: (controller, data, a zero prior [H, J], that plan's
    correction: its knots shifted to now minus the prior target it refined)."""
    ctrl = make_controller(setup, WALK, "rgb", config, backend="mujoco")
    data = perturbed_start(setup.world, 0, 0.0)
    ctrl.reset(data)
    ctrl.act(data)
    previous = ctrl.warm_start_source()
    correction = previous.shifted_knots(data.time) - torch.as_tensor(previous.prior_target, dtype=torch.float32)
    return ctrl, data, torch.zeros(2, setup.world.nu), correction


def test_carry_keeps_a_share_of_the_upper_body_correction_at_a_new_prior_target(setup):
    """MPPIConfig.carry: the mean for the prior's next target is that target plus the share of the last plan's
    correction, on the upper body only (carry_joints 'upper'); the legs restart at the prior's target."""
    ctrl, data, prior, correction = _after_the_first_plan(setup, MPPIConfig(num_samples=4, carry=0.5))
    legs = torch.tensor([any(w in n for w in LEG_JOINT_WORDS) for n in setup.info.joint_names])
    assert correction[:, ~legs].abs().max() > 1e-4  # the plan corrected the upper body: there is a share to keep
    mean = ctrl.mean_knots(data.time, prior, ctrl.prior.generation + 1, np.zeros(3))
    torch.testing.assert_close(mean[:, ~legs], 0.5 * correction[:, ~legs])
    assert torch.equal(mean[:, legs], prior[:, legs])
    with pytest.raises(ValueError, match="needs warm_start"):
        make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=4, carry=0.5), backend="mujoco",
                        loop=LoopConfig(mode="sync", warm_start=False))


def test_carry_when_standing_keeps_the_share_only_while_the_command_is_zero(setup):
    """carry_when 'standing': every joint's share while the prior's command is zero, none while it walks."""
    config = MPPIConfig(num_samples=4, carry=0.5, carry_joints="all", carry_when="standing")
    ctrl, data, prior, correction = _after_the_first_plan(setup, config)
    assert correction.abs().max() > 1e-4
    generation = ctrl.prior.generation + 1
    assert torch.equal(ctrl.mean_knots(data.time, prior, generation, np.array([0.0, 0.3, 0.0])), prior)
    torch.testing.assert_close(ctrl.mean_knots(data.time, prior, generation, np.zeros(3)), 0.5 * correction)


def test_async_metrics_say_where_the_planner_cycle_goes(setup):
    ctrl = make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=8), backend="mujoco", loop=ASYNC)
    traj = run_episode(setup.world, ctrl, 0.3, seed=0, realtime=True)
    m = planner_metrics(ctrl)
    assert m["planner_cycle_ms_mean"] >= m["planner_wait_ms_mean"] + m["planner_host_ms_mean"] > 0
    assert len(traj.act_time) == len(traj.time) and traj.max_lag >= 0.0


def test_async_planner_threads_on_warp_cpu(setup):
    """Two Warp planners in two threads on Warp's CPU device (its graph replay is not thread-safe: they take
    turns; without that this segfaulted)."""
    pytest.importorskip("mujoco_warp")
    ctrl = make_controller(setup, WALK, "rgb", MPPIConfig(num_samples=4), backend="warp",
                           loop=LoopConfig(mode="async", planner_threads=2))
    run_episode(setup.world, ctrl, 0.2, seed=0, realtime=True)
    assert all(p.stats.plans > 0 for p in ctrl.planners)


def test_replan_schedule_keeps_its_grid_when_a_plan_comes_late():
    schedule = ReplanSchedule(100.0)
    schedule.reset(0.0)
    assert schedule.due(0.0)
    schedule.planned(0.0)
    assert not schedule.due(0.005) and schedule.due(0.01)
    schedule.planned(0.023)  # late: the next plan is the grid's 0.03, not 0.033
    assert not schedule.due(0.0299) and schedule.due(0.03)
    with pytest.raises(ValueError, match="replan_rate must be > 0"):
        ReplanSchedule(0.0)
