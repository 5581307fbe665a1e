"""Tasks as data: schedules, references, pushes (validated up front) and the robustness suite's smallest case."""
import math

import numpy as np
import pytest

from rgb_warp.disturbances import Push
from rgb_warp.factory import make_controller
from rgb_warp.loop import run_episode
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.schedules import CommandSchedule, PiecewiseLinear
from rgb_warp.suite import (
    fewer_survive_p,
    markdown_table,
    over_the_stride,
    run_suite,
    smoke,
    stride_table,
    survival_summary,
    verdicts,
)
from rgb_warp.tasks import Task, get_task, lane_change, turn


@pytest.mark.parametrize("build,match", [
    (lambda: Push(1.0, -0.1, (0.0, 10.0, 0.0)), "duration must be > 0"),
    (lambda: Push(-1.0, 0.1, (0.0, 10.0, 0.0)), "time must be >= 0"),
    (lambda: Push.impulse(1.0, 30.0, "sideways"), "direction must be one of"),
    (lambda: Push(1.0, 0.1, (0.0, 10.0, 0.0), phase=1.5), "phase must be in"),
    (lambda: CommandSchedule((0.0, 2.0, 1.0), ((1, 0, 0),) * 3), "strictly increasing"),
    (lambda: CommandSchedule((0.0,), ((1, 0),)), "three finite numbers"),
    (lambda: PiecewiseLinear((0.0, 1.0), (0.0,)), "as many values as times"),
    (lambda: Task("t", 1.0, (1, 0, 0), {"lateral_position": {"weight": 1.0, "y_ref": 0.2}}), "has no parameter"),
    (lambda: Task("t", -1.0, (1, 0, 0)), "duration must be > 0"),
    (lambda: get_task("straight_walk").with_param("base_height", "z_des", 0.7), "has no cost term"),
])
def test_bad_task_inputs_are_refused(build, match):
    with pytest.raises(ValueError, match=match):
        build()


def test_line_guidance_follows_the_lateral_reference_and_can_be_switched_off():
    from rgb_warp.config import TaskConfig

    moved = TaskConfig(cost_params=("lateral_position.y_des=0:0,2:0.3",)).build("straight_walk")
    assert moved.param("heading", "y_line") == moved.param("lateral_position", "y_des") == PiecewiseLinear((0, 2),
                                                                                                        (0, 0.3))
    paper = TaskConfig(cost_params=("heading.lookahead=none",)).build("straight_walk")
    assert paper.param("heading", "lookahead") is None
    assert get_task("stand").param("heading", "lookahead") is None  # standing keeps the paper's heading cost


def test_command_schedule_constant_and_linear():
    s = CommandSchedule((0.0, 1.0), ((0.0, 0.0, 0.0), (1.0, 0.0, 0.5)))
    np.testing.assert_array_equal(s(0.5), [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(s(1.0), [1.0, 0.0, 0.5])
    linear = CommandSchedule(s.times, s.values, kind="linear")
    np.testing.assert_allclose(linear(0.5), [0.5, 0.0, 0.25])


def test_push_at_a_gait_phase_starts_on_the_phase():
    push = Push(1.01, 0.1, (0.0, 100.0, 0.0), phase=0.5)
    start = push.start_time(0.02, 1.0)
    k = round(start / 0.02)
    assert start >= 1.01 and ((k + 1) / 50) % 1.0 == pytest.approx(0.5)


def test_push_moves_the_robot_sideways_and_the_prior_follows_its_schedule(setup):
    task = get_task("stand").with_(duration=1.0)
    pushed = task.with_(pushes=(Push.impulse(0.2, 20.0, "left", duration=0.1),))
    ys = {}
    for name, t in (("still", task), ("pushed", pushed)):
        traj = run_episode(setup.world, make_controller(setup, t, "rl"), t.duration, seed=0, pushes=t.pushes)
        ys[name] = traj.base_pos[:, 1]
    assert ys["pushed"].max() - ys["still"].max() > 0.1  # 20 N s on ~35 kg: ~0.6 m/s sideways
    # a turn: the prior gets wz only inside its window, and the heading reference follows
    t = turn(0.5, start=0.2, stop=0.6, duration=0.8)
    traj = run_episode(setup.world, make_controller(setup, t, "rl"), t.duration, seed=0)
    m = episode_metrics(traj, t)
    assert math.isfinite(m["heading_rmse_deg"]) and m["heading_drift_deg"] > 2.0


def test_lane_change_metrics_use_its_reference(setup):
    task = lane_change(0.5, at=0.01, over=0.01, duration=0.4)
    traj = run_episode(setup.world, make_controller(setup, task, "rl"), task.duration, seed=0)
    assert episode_metrics(traj, task)["lateral_rmse"] > 0.4  # RL ignores the new lane half a metre away


def test_rgb_with_pushes_and_suite_smallest_case(setup):
    runs = run_suite(smoke(), MPPIConfig(num_samples=8))
    assert len(runs) == 2 and {r["controller"] for r in runs} == {"rl", "rgb"}
    rows = verdicts(smoke(), runs)
    assert len(rows) == 1 and rows[0]["episodes"] == 1 and "holds" in rows[0]
    assert 0 < rows[0]["rl_target_step"] < rows[0]["rgb_target_step"]  # RGB's corrections move the targets more
    heading = f"heading_rmse_deg {rows[0]['rl_others']['heading_rmse_deg']:.4g} / "  # the walk's second metric
    assert markdown_table(rows).splitlines()[2].endswith(
        f"| {heading}{rows[0]['rgb_others']['heading_rmse_deg']:.4g} | {rows[0]['rl_target_step']:.3f} | "
        f"{rows[0]['rgb_target_step']:.3f} |")
    assert runs[1]["plans"] > 100 and runs[1]["push"].startswith("left 10 N s")
    batched = run_suite(smoke(), MPPIConfig(num_samples=8), engine="batched")  # the same episodes, batched
    assert [(r["controller"], r["lateral_rmse"], r["plans"] if "plans" in r else None) for r in batched] == \
        [(r["controller"], r["lateral_rmse"], r["plans"] if "plans" in r else None) for r in runs]
    rgb = make_controller(setup, get_task("slow_walk"), "rgb", MPPIConfig(num_samples=4, ess_target=0.25),
                     backend="mujoco")
    traj = run_episode(setup.world, rgb, 0.2, seed=0)
    assert not traj.fell and rgb.planner_stats().plans > 10


def test_pushes_reach_the_world_in_async_mode_too(setup):
    from rgb_warp.config import LoopConfig
    from rgb_warp.loop import run_task

    task = get_task("stand").with_(duration=0.5, pushes=(Push.impulse(0.1, 20.0, "left", duration=0.1),))
    ctrl = make_controller(setup, task, "rgb", MPPIConfig(num_samples=4), backend="mujoco",
                           loop=LoopConfig(mode="async", planner_threads=1))
    traj = run_task(setup.world, ctrl, task, seed=0, realtime=True)
    ctrl.close()
    assert traj.base_pos[:, 1].max() > 0.1 and ctrl.planner_stats().plans > 0


def test_full_suite_pushes_the_walks_at_evenly_spaced_gait_phases():
    from rgb_warp.prior import GAIT_PERIOD, POLICY_DT
    from rgb_warp.suite import full

    def walk_pushes(cases):
        return {c.push: c.task.pushes[-1] for c in cases if c.task.name == "slow_walk" and c.push != "none"}

    two = walk_pushes(full(1))
    assert len(two) == 3 * 4 * 2 and {p.phase for p in two.values()} == {0.0, 0.5}
    eight = walk_pushes(full(1, phases=8))
    assert len(eight) == 3 * 4 * 8 and "forward 40 N s @ phase 0.12 after 3 s" in eight
    forward = [p for label, p in eight.items() if label.startswith("forward 40")]
    starts = sorted(p.start_time(POLICY_DT, GAIT_PERIOD) for p in forward)
    assert len(set(starts)) == 8 and starts[-1] - starts[0] < GAIT_PERIOD  # one stride, a push per phase
    assert len(full(1)) == 552 and len(full(1, phases=8)) == 552 + 2 * 10 * 3 * 4 * 6
    with pytest.raises(ValueError, match="phases must be 1 to 50"):
        full(1, phases=0)


def test_suite_batches_put_the_hardest_pushes_together():
    from rgb_warp.suite import batches, full, run_key

    cases = full(2)
    jobs = batches(cases, batch_size=64)
    assert sorted(run_key(c, kind) for kind, group in jobs for c in group) == \
        sorted(run_key(c, kind) for c in cases for kind in ("rl", "rgb"))
    hardest = lambda case: max((p.impulse_ns for p in case.task.pushes), default=0.0)
    for _, group in jobs:
        impulses = [hardest(c) for c in group]
        assert impulses == sorted(impulses, reverse=True)
    walks = [group for kind, group in jobs if kind == "rgb" and group[0].cell[:2] == ("fastsac", "straight_walk")]
    hard = [c for c in cases if c.cell[:2] == ("fastsac", "straight_walk") and hardest(c) == 40.0]
    assert len(hard) == 16 and all(c in walks[0] for c in hard)  # all in the walks' first batch, not spread


def test_lateral_error_splits_into_sway_and_drift():
    from rgb_warp.metrics import lateral_split

    t = np.arange(0, 10, 0.002)
    sway, drift = 0.03 * np.sin(2 * np.pi * t), 0.01 * t  # a 1 s gait sway on a slow drift
    split = lateral_split(sway + drift, 500)
    assert split["lateral_sway_rmse"] == pytest.approx(0.03 / math.sqrt(2), rel=0.02)
    inner = drift[250:-250]
    assert split["lateral_drift_rmse"] == pytest.approx(float(np.sqrt(np.mean(inner**2))), rel=0.01)
    assert math.isnan(lateral_split(sway[:400], 500)["lateral_sway_rmse"])


def test_target_step_rms_measures_the_targets_change_per_policy_period():
    from rgb_warp.metrics import target_step_rms

    steps = np.arange(1000)[:, None]
    assert target_step_rms(np.zeros((1000, 29)), 0.002) == 0.0
    ramp = 0.001 * steps * np.ones((1, 29))  # 1 mrad per 2 ms step: 10 mrad per 20 ms period
    assert target_step_rms(ramp, 0.002) == pytest.approx(0.01)
    jitter = 0.05 * (-1.0) ** (steps // 10) * np.ones((1, 29))  # +-0.05 rad, switching every 20 ms
    assert target_step_rms(jitter, 0.002) == pytest.approx(0.1)


def test_fewer_survivals_get_a_fisher_exact_p_value():
    assert fewer_survive_p(0, 5, 5) == pytest.approx(1 / 252)  # one way in C(10, 5) to deal 5 survivors
    assert fewer_survive_p(2, 4, 5) == pytest.approx(55 / 210)
    assert fewer_survive_p(4, 5, 5) == pytest.approx(0.5) and fewer_survive_p(5, 5, 5) == 1.0
    fisher_exact = pytest.importorskip("scipy.stats").fisher_exact  # the library's test agrees on every 5-seed cell
    for rgb in range(6):
        for rl in range(6):
            table = [[rgb, 5 - rgb], [rl, 5 - rl]]
            assert fewer_survive_p(rgb, rl, 5) == pytest.approx(fisher_exact(table, alternative="less")[1])
    rows = [{"rgb_survived": 0, "rl_survived": 5, "survival_p": 1 / 252}, {"rgb_survived": 2, "rl_survived": 4,
             "survival_p": 55 / 210}, {"rgb_survived": 5, "rl_survived": 5, "survival_p": 1.0}]
    assert survival_summary(rows) == "RGB survives less often than RL in 2 cells (1 of them with p < 0.05)"


def test_cells_pushed_at_gait_phases_pool_over_the_stride():
    def row(push, rl, rgb, task="slow_walk"):
        return {"prior": "ppo", "task": task, "push": push, "episodes": 16, "rl_survived": rl, "rgb_survived": rgb}

    rows = [row("none", 16, 16), row("forward 40 N s @ 3 s", 16, 0, task="stand"),
            row("forward 40 N s @ phase 0.00 after 3 s", 16, 11), row("forward 40 N s @ phase 0.50 after 3 s", 9, 16),
            row("left 10 N s @ phase 0.00 after 3 s", 16, 16), row("left 10 N s @ phase 0.50 after 3 s", 16, 15),
            row("left 20 N s @ phase 0.00 after 3 s", 16, 16)]  # one phase only: nothing to pool
    pooled = over_the_stride(rows)
    assert [(g["push"], g["phases"], g["episodes"], g["rl_survived"], g["rgb_survived"]) for g in pooled] == [
        ("forward 40 N s after 3 s", 2, 32, 25, 27), ("left 10 N s after 3 s", 2, 32, 32, 31)]
    assert pooled[0]["survival_p"] == pytest.approx(fewer_survive_p(27, 25, 32))  # a shift, RGB not worse overall
    assert pooled[1]["survival_p"] == pytest.approx(0.5)
    table = stride_table(pooled).splitlines()
    assert table[2] == "| ppo | slow_walk | forward 40 N s after 3 s | 2 | 25/32 | 27/32 |  |"
    assert table[3] == "| ppo | slow_walk | left 10 N s after 3 s | 2 | 32/32 | 31/32 | 0.5 |"
    assert survival_summary(pooled, unit="pushes") == ("RGB survives less often than RL in 1 pushes "
                                                       "(0 of them with p < 0.05)")
    assert over_the_stride(rows[:2]) == []
