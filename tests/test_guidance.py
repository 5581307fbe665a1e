"""Lateral command guidance: far off its line, RGB's prior is commanded back to it; within the deadband the command
is the task's; one episode and a batch compute the same commands and gait phases."""
import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import LoopConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup, make_controller, planner_options
from rgb_warp.guidance import (
    GuidanceConfig,
    command_limits,
    command_offsets,
    guided_commands,
    guides,
    lateral_reference,
)
from rgb_warp.loop import run_task
from rgb_warp.mppi import MPPIConfig
from rgb_warp.prior import BatchGaitClock, GaitClock
from rgb_warp.recovery import RecoveryConfig
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.tasks import get_task, lane_change, turn

CONFIG = GuidanceConfig(gain=2.0, deadband=0.1, max_speed=0.5)
OFF = RobustnessConfig(guidance=GuidanceConfig(gain=0.0))
UNCAPPED = RobustnessConfig(guidance=GuidanceConfig(pushed_max_speed=None))


def _pushed_stand(duration: float):
    """Standing, pushed 30 N s to the left at 0.5 s."""
    return replace(get_task("stand"), duration=duration).with_(pushes=(Push.impulse(0.5, 30.0, "left"),))


def _qpos(y: float, yaw: float) -> torch.Tensor:
    q = torch.zeros(36, dtype=torch.float64)
    q[1], q[3], q[6] = y, math.cos(yaw / 2), math.sin(yaw / 2)
    return q


def test_offsets_point_back_to_the_line_in_the_heading_frame():
    qpos = torch.stack([_qpos(0.05, 0.0), _qpos(0.3, 0.0), _qpos(-0.3, math.pi / 2), _qpos(2.0, 0.0)])
    offsets = command_offsets(CONFIG, qpos, torch.zeros(4, dtype=torch.float64))
    assert torch.equal(offsets[0], torch.zeros(3, dtype=torch.float64))  # within the deadband: exactly none
    torch.testing.assert_close(offsets[1], torch.tensor([0.0, -0.4, 0.0], dtype=torch.float64))  # 2 x 0.2 m, to -y
    # facing +y, 0.3 m to the right of the line: back to +y is straight ahead
    torch.testing.assert_close(offsets[2], torch.tensor([0.4, 0.0, 0.0], dtype=torch.float64), atol=1e-12, rtol=0)
    assert offsets[3, 1].item() == pytest.approx(-0.5)  # at most max_speed


def test_a_pushed_robot_is_guided_at_most_at_the_pushed_speed():
    capped = replace(CONFIG, pushed_max_speed=0.2)
    qpos = torch.stack([_qpos(2.0, 0.0), _qpos(2.0, 0.0), _qpos(0.15, 0.0)])
    offsets = command_offsets(capped, qpos, torch.zeros(3, dtype=torch.float64), torch.tensor([True, False, True]))
    assert offsets[:, 1].tolist() == pytest.approx([-0.2, -0.5, -0.1])  # capped; not pushed; under the cap anyway
    assert torch.equal(command_offsets(CONFIG, qpos, torch.zeros(3, dtype=torch.float64), torch.ones(3, dtype=bool)),
                       command_offsets(CONFIG, qpos, torch.zeros(3, dtype=torch.float64)))  # no pushed speed: as ever


def test_a_guided_command_stays_within_the_policy_command_ranges():
    """Turned 60 deg toward its line by a push, 1 m off: the offset has a forward part, but vx stays at 1 (the
    policy's range); the lateral part is kept; a zero offset leaves even an out-of-range command as it is."""
    limits = command_limits({"lin_vel_x": [-1.0, 1.0], "lin_vel_y": [-1.0, 1.0], "ang_vel_yaw": [-1.0, 1.0]})
    qpos = torch.stack([_qpos(1.0, -math.pi / 3), _qpos(0.0, 0.0)])
    command = torch.tensor([[1.0, 0.0, 0.0], [1.2, 0.0, 0.0]], dtype=torch.float64)
    guided = guided_commands(CONFIG, command, qpos, torch.zeros(2, dtype=torch.float64), limits)
    offset = command_offsets(CONFIG, qpos[:1], torch.zeros(1, dtype=torch.float64))[0]
    assert offset[0] > 0.3 and guided[0, 0].item() == 1.0
    assert guided[0, 1].item() == pytest.approx(offset[1].item())
    assert torch.equal(guided[1], command[1])
    assert torch.isinf(command_limits({})[1]).all()  # a policy without ranges: unbounded


def test_bad_guidance_settings_are_refused():
    with pytest.raises(ValueError, match="guidance"):
        GuidanceConfig(gain=-1.0)
    with pytest.raises(ValueError, match="guidance"):
        GuidanceConfig(deadband=math.nan)
    with pytest.raises(ValueError, match="pushed max speed"):
        GuidanceConfig(pushed_max_speed=-0.1)


def test_only_tasks_with_a_lateral_reference_are_guided():
    on = GuidanceConfig()
    assert guides(on, get_task("straight_walk")) and lateral_reference(get_task("straight_walk")) is None  # start y
    assert lateral_reference(lane_change(0.3)) is not None
    assert not guides(on, get_task("squat")) and not guides(on, turn(0.5))
    assert not guides(GuidanceConfig(gain=0.0), get_task("straight_walk"))
    assert not guides(on, get_task("straight_walk"), prior_in_loop=True)


def test_the_batch_clock_follows_the_episode_clock_bit_for_bit():
    commands = [(0.0, 0.0, 0.0)] * 3 + [(0.0, 0.3, 0.0)] * 60 + [(0.0, 0.005, 0.0)] * 2 + [(1.0, -0.2, 0.1)] * 80
    single, batch = GaitClock(), BatchGaitClock(1, "cpu")
    for command in commands:
        expected = single.update(np.array(command))
        got = batch.update(torch.tensor([command], dtype=torch.float64))[0].numpy()
        np.testing.assert_array_equal(expected, got)


@pytest.fixture(scope="module")
def fast_setup(assets):
    return load_setup("fastsac", assets, planner=planner_options("fast"))


def test_a_pushed_standing_robot_steps_back_and_a_batch_equals_its_episodes(fast_setup):
    """FastSAC standing, 30 N s to the left at 0.5 s: guided RGB steps back toward its spot (the gait clock starts),
    without guidance it stays where the push left it; the batch of both equals the episodes one by one."""
    stand = _pushed_stand(2.5)
    config = MPPIConfig(num_samples=8)
    guided = run_task(fast_setup.world, make_controller(fast_setup, stand, "rgb", config, "mujoco",
                                                        LoopConfig(mode="sync")), stand, seed=0)
    batch = run_batch(fast_setup, [Episode(stand, 0)], "rgb", config)[0].trajectory
    unguided = run_batch(fast_setup, [Episode(stand, 0)], "rgb", config, robustness=OFF)[0].trajectory
    np.testing.assert_array_equal(guided.qpos, batch.qpos)
    assert not guided.fell and not unguided.fell
    peak = guided.base_pos[:, 1].max()
    assert peak > 0.25  # the push moved it
    assert guided.base_pos[-1, 1] < unguided.base_pos[-1, 1] - 0.1


def test_a_pushed_speed_slows_the_return_in_an_episode_and_its_batch_alike(fast_setup):
    """The standing robot of the test above with the guidance at most 0.1 m/s while pushed (the whole episode after
    the push): it returns more slowly than at the full speed, the batch equal to the episode bit for bit."""
    stand = _pushed_stand(2.5)
    config = MPPIConfig(num_samples=8)
    slow = RobustnessConfig(guidance=GuidanceConfig(pushed_max_speed=0.1))
    episode = run_task(fast_setup.world, make_controller(fast_setup, stand, "rgb", config, "mujoco",
                                                         LoopConfig(mode="sync"), slow), stand, seed=0)
    batch = run_batch(fast_setup, [Episode(stand, 0)], "rgb", config, robustness=slow)[0].trajectory
    full = run_batch(fast_setup, [Episode(stand, 0)], "rgb", config, robustness=UNCAPPED)[0].trajectory
    np.testing.assert_array_equal(episode.qpos, batch.qpos)
    assert not episode.fell
    assert episode.base_pos[-1, 1] > full.base_pos[-1, 1] + 0.05


def test_with_the_recovery_gate_off_the_pushed_speed_never_acts(fast_setup):
    """The gate tells the guidance of a push: switched off (recovery speed 0), a pushed speed changes nothing."""
    stand = _pushed_stand(1.5)
    config = MPPIConfig(num_samples=8)
    gate_off = RecoveryConfig(speed=0.0)
    capped = RobustnessConfig(gate_off, GuidanceConfig(pushed_max_speed=0.1))
    uncapped = RobustnessConfig(gate_off, GuidanceConfig(pushed_max_speed=None))
    episode = run_task(fast_setup.world, make_controller(fast_setup, stand, "rgb", config, "mujoco",
                                                         LoopConfig(mode="sync"), capped), stand, seed=0)
    runs = [run_batch(fast_setup, [Episode(stand, 0)], "rgb", config, robustness=r)[0].trajectory
            for r in (capped, uncapped)]
    np.testing.assert_array_equal(runs[0].qpos, runs[1].qpos)
    np.testing.assert_array_equal(episode.qpos, runs[1].qpos)
    assert runs[0].base_pos[:, 1].max() > 0.25  # it was pushed


def test_pure_rl_and_the_paper_walk_are_not_guided(fast_setup):
    walk = replace(get_task("straight_walk"), duration=0.6)
    rl = make_controller(fast_setup, walk, "rl")
    rgb = make_controller(fast_setup, walk, "rgb", MPPIConfig(num_samples=4), "mujoco", LoopConfig(mode="sync"))
    assert rl.guidance is None and rgb.prior.guidance is not None
    off = make_controller(fast_setup, walk, "rgb", MPPIConfig(num_samples=4), "mujoco", LoopConfig(mode="sync"), OFF)
    on_run, off_run = (run_task(fast_setup.world, c, walk, seed=0) for c in (rgb, off))
    assert np.abs(on_run.base_pos[:, 1]).max() < GuidanceConfig().deadband  # never beyond the deadband: the same walk
    np.testing.assert_array_equal(on_run.qpos, off_run.qpos)
