"""The recovery gate: the planner yields to the prior after a push, never on an undisturbed walk."""
import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest
import torch

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import LoopConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup, make_controller, planner_options
from rgb_warp.foresight import EpisodeForesight, decide, forecast_model
from rgb_warp.guidance import GuidanceConfig
from rgb_warp.loop import run_task
from rgb_warp.mppi import MPPIConfig
from rgb_warp.recovery import AUTO_FORESIGHT, RecoveryConfig, RecoveryGate, blended
from rgb_warp.robot import standing_state
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.tasks import get_task


def test_gate_yields_for_hold_after_a_velocity_jump():
    gate = RecoveryGate(RecoveryConfig(speed=0.9, hold=0.1, time_constant=0.5), dt=0.01)
    qvel = torch.zeros(2, 35, dtype=torch.float64)
    qvel[:, 0] = 0.7  # walking
    qpos = torch.zeros(2, 36, dtype=torch.float64)
    qpos[:, 3] = 1.0  # upright, heading +x
    flags = []
    for k in range(60):
        v = qvel.clone()
        if 20 <= k < 25:
            v[1, 1] = 1.5  # a push to the left on the second robot
        flags.append(gate.update(k * 0.01, v, qpos))
    flags = torch.stack(flags)
    assert not flags[:, 0].any() and not flags[:20, 1].any()
    assert flags[20:35, 1].all() and not flags[40:, 1].any()
    assert not RecoveryGate(RecoveryConfig(speed=0.0), 0.01).update(0.0, qvel, qpos).any()  # 0: off
    # pushed (the walking legs' full noise): from the push until noise_hold after the gate closed
    held = RecoveryGate(RecoveryConfig(speed=0.9, hold=0.1, time_constant=0.5, noise_hold=0.2), dt=0.01)
    assert held.pushed(0.0) is None  # before the first update
    pushed = []
    for k in range(60):
        v = qvel.clone()
        if 20 <= k < 25:
            v[1, 1] = 1.5
        held.update(k * 0.01, v, qpos)
        pushed.append(held.pushed(k * 0.01))
    pushed = torch.stack(pushed)
    assert not pushed[:, 0].any() and not pushed[:20, 1].any() and pushed[20:55, 1].all() and not pushed[58:, 1].any()
    with pytest.raises(ValueError, match="time constant"):
        RecoveryConfig(time_constant=0.0)


def test_gate_axes_measure_the_jump_in_the_pelvis_heading_frame():
    """axis 'lateral': a forward push does not gate, a sideways one does, in the pelvis' frame (a robot facing
    +y is pushed sideways by a jump along world x); 'no-forward': a backward push gates, a forward one not."""
    gate = RecoveryGate(RecoveryConfig(speed=0.9, axis="lateral"), dt=0.01)
    qpos = torch.zeros(3, 36, dtype=torch.float64)
    qpos[:2, 3] = 1.0  # robots 0, 1 face +x
    qpos[2, 3] = qpos[2, 6] = math.sqrt(0.5)  # robot 2 faces +y (yaw 90 deg)
    qvel = torch.zeros(3, 35, dtype=torch.float64)
    assert not gate.update(0.0, qvel, qpos).any()
    qvel[0, 0] = qvel[1, 1] = qvel[2, 0] = 1.2  # forward for 0; sideways for 1 and 2
    assert gate.update(0.01, qvel, qpos).tolist() == [False, True, True]
    no_forward = RecoveryGate(RecoveryConfig(speed=0.9, axis="no-forward"), dt=0.01)
    qvel[:] = 0
    assert not no_forward.update(0.0, qvel, qpos).any()
    qvel[0, 0], qvel[1, 0], qvel[2, 1] = 1.2, -1.2, 1.2  # forward for 0 and 2, backward for 1
    assert no_forward.update(0.01, qvel, qpos).tolist() == [False, True, False]
    with pytest.raises(ValueError, match="recovery axis"):
        RecoveryConfig(axis="vertical")


def test_blend_on_forward_keeps_the_blend_only_where_a_push_from_behind_opened_the_gate():
    """The jump that opens the gate sets its blend until it closes: a later sideways jump (the veer after a push
    from behind) does not take it away; a sideways or backward opening gets the prior alone."""
    gate = RecoveryGate(RecoveryConfig(speed=0.9, hold=0.1, blend=0.5, blend_on="forward"), dt=0.01)
    qpos = torch.zeros(3, 36, dtype=torch.float64)
    qpos[:, 3] = 1.0  # all face +x
    qvel = torch.zeros(3, 35, dtype=torch.float64)
    gate.update(0.0, qvel, qpos)
    qvel[0, 0], qvel[1, 1], qvel[2, 0] = 1.2, 1.2, -1.2  # from behind, from the side, from the front
    assert gate.update(0.01, qvel, qpos).all() and gate.share.tolist() == [0.5, 0.0, 0.0]
    qvel[0, 0], qvel[0, 1] = 0.0, 2.0  # robot 0 veers off sideways while the gate is open
    assert gate.update(0.02, qvel, qpos)[0] and gate.share.tolist() == [0.5, 0.0, 0.0]
    every = RecoveryGate(RecoveryConfig(blend=0.3, blend_on="all"), 0.01)
    every.update(0.0, qvel * 0, qpos)
    assert every.update(0.01, qvel, qpos).all() and every.share.tolist() == [0.3] * 3  # 'all': every opening
    with pytest.raises(ValueError, match="blend_on"):
        RecoveryConfig(blend_on="sideways")


def test_a_spin_soon_after_a_push_from_behind_keeps_the_whole_correction():
    """Four robots pushed (a forward jump, robot 3 a sideways one) at 0.1 s: robot 0 spins at once (its yaw rate
    3 rad/s off its average 0.05 s after the opening) and keeps the whole correction until the gate closes; robot 1
    does not spin (the blend); robot 2 spins only after the window (the blend); robot 3, pushed sideways, spins at
    once but its gate has the prior alone. A yaw rate the robot already turned at does not count; spin inf: off;
    blend 0: the prior alone unless it spins."""
    qpos = torch.zeros(4, 36, dtype=torch.float64)
    qpos[:, 3] = 1.0

    def shares(config, steps):
        gate = RecoveryGate(config, dt=0.002)
        for k in range(steps):
            v = torch.zeros(4, 35, dtype=torch.float64)
            v[:, 5] = 0.5  # all turning steadily
            if 50 <= k < 60:
                v[:3, 0], v[3, 1] = 1.5, 1.5  # the pushes
            if k >= 75:
                v[[0, 3], 5] = 3.5  # the spins: at once (0.05 s after the opening)
            if k >= 200:
                v[2, 5] = 3.5  # 0.3 s after it: the stagger's
            recovering = gate.update(k * 0.002, v, qpos)
        return recovering.tolist(), gate.share.tolist()

    config = RecoveryConfig(speed=0.9, hold=0.3, blend=0.5, blend_on="forward", spin=1.0, spin_window=0.2)
    assert shares(config, 61) == ([True] * 4, [0.5, 0.5, 0.5, 0.0])
    assert shares(config, 151) == ([True] * 4, [1.0, 0.5, 0.5, 0.0])
    assert shares(config, 206) == ([True] * 4, [1.0, 0.5, 0.5, 0.0])  # robot 2 spinning since 0.4 s
    assert shares(replace(config, spin=math.inf), 251)[1] == [0.5, 0.5, 0.5, 0.0]
    # with the prior alone after a push from behind (blend 0) a spin still hands the robot to the whole correction
    assert shares(replace(config, blend=0.0), 151) == ([True] * 4, [1.0, 0.0, 0.0, 0.0])
    # blend_on 'all': every opening keeps the blend, and a spin after any of them the whole correction
    assert shares(replace(config, blend_on="all"), 151) == ([True] * 4, [1.0, 0.5, 0.5, 1.0])
    for bad in ({"spin": -1.0}, {"spin_window": -0.1}, {"spin_window": math.inf}):
        with pytest.raises(ValueError, match="recovery spin"):
            RecoveryConfig(**bad)


@pytest.fixture(scope="module")
def fast_setup(assets):
    return load_setup("fastsac", assets, planner=planner_options("fast"))


def test_gate_keeps_rgb_up_where_the_paper_planner_falls(fast_setup):
    """Seed 0, a 60 N s push to the left at 1 s: without the gate RGB with the paper's (quadratic) costs tips over,
    the prior alone and RGB with the gate walk on; so does RGB with saturating costs and no gate (the weights stay
    less greedy after the push; the lateral error taken now, not ahead at the drift); an undisturbed walk never
    yields."""
    walk = replace(get_task("straight_walk"), duration=3.0).with_param("lateral_position", "drift_lookahead", 0.0)
    quadratic = walk.with_param("lateral_position", "saturation", None).with_param("heading", "saturation", None)
    push = (Push.impulse(1.0, 60.0, "left"),)
    pushed, saturating = Episode(quadratic.with_(pushes=push), 0), Episode(walk.with_(pushes=push), 0)
    config = MPPIConfig(num_samples=32)
    no_gate = RobustnessConfig(recovery=RecoveryConfig(speed=0.0))
    off = run_batch(fast_setup, [pushed], "rgb", config, robustness=no_gate)[0]
    saturated_off = run_batch(fast_setup, [saturating], "rgb", config, robustness=no_gate)[0]
    on, calm = run_batch(fast_setup, [pushed, Episode(quadratic, 0)], "rgb", config)
    rl = run_batch(fast_setup, [pushed], "rl")[0]
    assert off.trajectory.fell and not rl.trajectory.fell
    assert not saturated_off.trajectory.fell and saturated_off.stats.recovery_steps == 0
    assert not on.trajectory.fell and on.stats.recovery_steps > 100
    assert calm.stats.recovery_steps == 0 and not calm.trajectory.fell


def test_blend_keeps_a_share_of_the_planners_correction_while_recovering():
    prior, planned = torch.zeros(2, 3, dtype=torch.float64), torch.ones(2, 3, dtype=torch.float64)
    out = blended(torch.tensor([0.25, 0.25], dtype=torch.float64), torch.tensor([True, False]), prior, planned)
    assert out[0].tolist() == [0.25] * 3 and out[1].tolist() == [1.0] * 3
    assert blended(torch.zeros(1, dtype=torch.float64), torch.tensor([True]), prior[:1], planned[:1]).tolist() == \
        [[0.0] * 3]
    assert blended(0.5, True, prior[0].numpy(), planned[0].numpy()).tolist() == [0.5] * 3
    for bad in (-0.1, 1.5, math.nan):
        with pytest.raises(ValueError, match="blend"):
            RecoveryConfig(blend=bad)


def test_clip_bounds_each_joints_kept_correction_while_recovering():
    prior = torch.zeros(2, 3, dtype=torch.float64)
    planned = torch.tensor([[0.3, -0.05, -0.4]] * 2, dtype=torch.float64)
    full = torch.ones(2, dtype=torch.float64)
    out = blended(full, torch.tensor([True, False]), prior, planned, clip=0.1)
    assert out[0].tolist() == [0.1, -0.05, -0.1] and out[1].tolist() == planned[1].tolist()
    assert blended(0.5, True, prior[0].numpy(), planned[0].numpy(), 0.1).tolist() == [0.1, -0.025, -0.1]
    assert torch.equal(blended(full, torch.tensor([True, True]), prior, planned), planned)  # inf: no bound
    for bad in (-0.1, math.nan):
        with pytest.raises(ValueError, match="clip"):
            RecoveryConfig(clip=bad)


def test_a_blended_gate_acts_alike_in_the_sync_controller_and_a_batch(fast_setup):
    """A 60 N s push: with blend 0.5 and clip 0.05 on every opening the recovering steps execute half the
    correction within 0.05 rad, in both loops alike (the executed targets bit for bit); without foresight (whose
    forecasts run only while the gate reports a push) blend 1 without a clip is the gate off, and the default
    blend (a bounded correction on forward openings only) gives this sideways push the prior alone."""
    walk = replace(get_task("straight_walk"), duration=1.6)
    pushed = walk.with_(pushes=(Push.impulse(1.0, 60.0, "left"),))
    config = MPPIConfig(num_samples=8)
    half = RobustnessConfig(recovery=RecoveryConfig(blend=0.5, blend_on="all", clip=0.05))
    controller = make_controller(fast_setup, pushed, "rgb", config, "mujoco", LoopConfig(mode="sync"), half)
    single = run_task(fast_setup.world, controller, pushed, seed=0)
    assert controller.stats.recovery_steps > 100
    controller.close()
    batch = run_batch(fast_setup, [Episode(pushed, 0)], "rgb", config, robustness=half)[0]
    assert torch.equal(torch.as_tensor(single.q_des), torch.as_tensor(batch.trajectory.q_des))
    uncapped = GuidanceConfig(pushed_max_speed=None)  # the guidance's pushed speed would tell the two apart
    ungated = RobustnessConfig(recovery=RecoveryConfig(speed=0.0, foresight=0.0), guidance=uncapped)
    settings = (RobustnessConfig(RecoveryConfig(blend=1.0, blend_on="all", clip=math.inf, foresight=0.0), uncapped),
                ungated, RobustnessConfig(recovery=RecoveryConfig(blend=0.0, foresight=0.0)))
    full, off, prior_alone = (run_batch(fast_setup, [Episode(pushed, 0)], "rgb", config, robustness=r)[0]
                              for r in settings)
    assert torch.equal(torch.as_tensor(full.trajectory.q_des), torch.as_tensor(off.trajectory.q_des))
    assert not torch.equal(torch.as_tensor(batch.trajectory.q_des), torch.as_tensor(prior_alone.trajectory.q_des))
    blind = RobustnessConfig(recovery=RecoveryConfig(foresight=0.0))
    default = run_batch(fast_setup, [Episode(pushed, 0)], "rgb", config, robustness=blind)[0]
    assert torch.equal(torch.as_tensor(default.trajectory.q_des), torch.as_tensor(prior_alone.trajectory.q_des))


def test_rate_after_push_needs_the_recovery_gate():
    """The heading's rate_after_push acts while the gate reports a push: with the gate off it would never act, so
    such a task is refused before anything is built."""
    walk = get_task("straight_walk").with_param("heading", "max_rate", 0.5).with_param("heading", "rate_after_push",
                                                                                         True)
    RobustnessConfig().check_task(walk)
    RobustnessConfig(recovery=RecoveryConfig(speed=0.0)).check_task(get_task("straight_walk"))
    with pytest.raises(ValueError, match="rate_after_push needs the recovery gate"):
        RobustnessConfig(recovery=RecoveryConfig(speed=0.0)).check_task(walk)


def test_foresight_shields_where_only_the_plan_falls_and_keeps_the_whole_correction_where_the_prior_falls():
    plan = torch.tensor([True, True, False, False, True])
    prior = torch.tensor([False, True, False, True, True])
    gate_open = torch.tensor([True, True, True, True, False])
    shielded, whole = decide(plan, prior, gate_open)
    assert shielded.tolist() == [True, False, False, False, False]
    assert whole.tolist() == [False, True, False, True, False]
    gate = RecoveryGate(RecoveryConfig(), dt=0.002)
    qpos = torch.zeros(2, 36, dtype=torch.float64)
    qpos[:, 3] = 1.0
    gate.update(0.0, torch.zeros(2, 35, dtype=torch.float64), qpos)
    gate.keep_whole_correction(torch.tensor([False, True]))
    assert gate.share.tolist() == [0.5, 1.0]
    for bad in (-0.1, math.inf, math.nan, "often"):
        with pytest.raises(ValueError, match="foresight"):
            RecoveryConfig(foresight=bad)
    auto = RecoveryConfig()  # 'auto': on in the synchronous loop only, off where it is not built
    assert (auto.foresight_seconds("sync"), auto.foresight_seconds("async"), auto.foresight_seconds("sync", True)) \
        == (AUTO_FORESIGHT, 0.0, 0.0)
    with pytest.raises(ValueError, match="asynchronous"):
        RecoveryConfig(foresight=1.0).foresight_seconds("async")
    for bad in (0, 1.5, -2):
        with pytest.raises(ValueError, match="foresight_every must be an integer >= 1"):
            RecoveryConfig(foresight_every=bad)
    with pytest.raises(ValueError, match="unknown recovery foresight model 'oracle'"):
        RecoveryConfig(foresight_model="oracle")
    every_fifth = RecoveryConfig(foresight_every=5)
    assert [every_fifth.forecasts_at(k * 0.02) for k in range(6)] == [True, False, False, False, False, True]


def test_foresight_on_a_planner_model_needs_a_timestep_that_divides_the_policy_period(fast_setup):
    odd = mujoco.MjModel.from_xml_string("<mujoco><option timestep='0.003'/><worldbody/></mujoco>")
    assert forecast_model(fast_setup.world, fast_setup.planner_model, "planner") is fast_setup.planner_model
    with pytest.raises(ValueError, match="timestep to divide the policy period"):
        forecast_model(fast_setup.world, odd, "planner")


def test_a_forecast_sees_a_tipping_robot_fall_and_a_standing_one_stand(fast_setup):
    """The forecast runs the world's model (or the planner's) on with the prior alone: a robot tilted 60 deg falls
    within 1 s, the standing start does not, and the world's state is not touched."""
    task = get_task("stand")
    prior = make_controller(fast_setup, task, "rl")
    standing = standing_state(fast_setup.world)
    tipping = standing_state(fast_setup.world)
    tipping.qpos[3:7] = [np.cos(np.pi / 6), np.sin(np.pi / 6), 0.0, 0.0]
    tipping.qvel[3] = 2.0
    for model in (fast_setup.world, fast_setup.planner_model):  # the planner's: its own timestep (0.005 s)
        foresight = EpisodeForesight(model, 1.0)
        for data, falls in ((standing, False), (tipping, True)):
            prior.reset(data)
            before = data.qpos.copy()
            assert foresight.falls(data, prior, prior.act(data)) == falls
            np.testing.assert_array_equal(data.qpos, before)
