"""Batches run at once (rgb_warp.batched.concurrent): on the CPU bit for bit what each gives alone; through the
suite, the same records as one batch at a time; refused where it cannot run."""
import json
from dataclasses import replace

import numpy as np
import pytest
import torch

from rgb_warp.batched.concurrent import run_concurrently
from rgb_warp.batched.runner import Episode, prepare_batch, run_batch
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup, planner_options
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.recovery import RecoveryConfig
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.suite import SUITES, run_suite
from rgb_warp.tasks import get_task

CONFIG = MPPIConfig(num_samples=8)
FORESEEING = RobustnessConfig(recovery=RecoveryConfig(foresight=0.3))  # short forecasts: a cheap test
WALK = get_task("straight_walk").with_(duration=0.5)
PUSHED = [Episode(WALK, 0), Episode(WALK.with_(pushes=(Push.impulse(0.2, 60.0, "left"),)), 1)]


@pytest.fixture(scope="module")
def fast_setup(assets):
    return load_setup("fastsac", assets, planner=planner_options("fast"))


def test_batches_run_at_once_equal_each_run_alone(fast_setup):
    """An RGB batch forecasting after a push beside a pure-RL batch, in two threads."""
    alone = [run_batch(fast_setup, PUSHED, "rgb", CONFIG, "mujoco", robustness=FORESEEING),
             run_batch(fast_setup, PUSHED[::-1], "rl")]
    together = run_concurrently([prepare_batch(fast_setup, PUSHED, "rgb", CONFIG, "mujoco", robustness=FORESEEING),
                                 prepare_batch(fast_setup, PUSHED[::-1], "rl")])
    for one, other in zip(alone, together):
        for a, b in zip(one, other):
            assert (a.trajectory.fell, a.trajectory.fall_time) == (b.trajectory.fell, b.trajectory.fall_time)
            np.testing.assert_array_equal(a.trajectory.qpos, b.trajectory.qpos)
            np.testing.assert_array_equal(a.trajectory.q_des, b.trajectory.q_des)
    assert together[0][1].stats.shielded_steps == alone[0][1].stats.shielded_steps
    assert alone[0][1].stats.recovery_steps > 0  # the push opened the gate: the batch forecast


def test_the_suite_gives_the_same_records_with_concurrent_batches():
    cases = SUITES["smoke"]()
    config = replace(CONFIG, seed=0)
    timing = ("wall_time", "real_time", "latency", "act_ms")
    runs = [run_suite(cases, config, engine="batched", concurrent=k) for k in (1, 2)]
    strip = lambda records: json.dumps([{k: v for k, v in r.items() if not any(t in k for t in timing)}
                                        for r in records], sort_keys=True, default=str)  # as text: nan equals nan
    assert len(runs[1]) == 2 and strip(runs[0]) == strip(runs[1])
    with pytest.raises(ValueError, match=r"concurrent batches \(2\) need the batched engine"):
        run_suite(cases, config, engine="episodes", concurrent=2)


def test_batches_on_two_devices_are_refused(fast_setup, monkeypatch):
    batches = [prepare_batch(fast_setup, PUSHED[:1], "rl") for _ in range(2)]
    monkeypatch.setattr(batches[1], "device", torch.device("meta"))
    with pytest.raises(ValueError, match="batches run at once must share a device"):
        run_concurrently(batches)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
def test_cuda_batches_at_once_walk_as_one_at_a_time(fast_setup):
    """Two MuJoCo Warp batches in their own streams, each capturing its planning graph in its thread, walk as
    they do alone (GPU runs are not bit-reproducible: compared by metrics)."""
    walk = get_task("straight_walk").with_(duration=1.0)
    episodes = [Episode(walk, 0), Episode(walk.with_(pushes=(Push.impulse(0.4, 40.0, "forward"),)), 1)]
    alone = run_batch(fast_setup, episodes, "rgb", MPPIConfig(), "warp")
    together = run_concurrently([prepare_batch(fast_setup, episodes, "rgb", MPPIConfig(), "warp")
                                 for _ in range(2)])
    for batch in together:
        assert {r.graph_mode for r in batch} == {"plan"} and {r.world_graph_mode for r in batch} == {"step"}
        for a, b in zip(alone, batch):
            ma, mb = episode_metrics(a.trajectory, walk), episode_metrics(b.trajectory, walk)
            assert ma["fell"] == mb["fell"]
            assert abs(ma["lateral_rmse"] - mb["lateral_rmse"]) < 5e-3
