"""The batched runner: E episodes stepped together equal the same episodes run one by one (bit for bit on the
CPU), with their own seeds, pushes, command schedules and cost references; bad batches are refused."""
from dataclasses import replace

import mujoco
import numpy as np
import pytest
import torch

from rgb_warp.batched.runner import Episode, batched_cost, run_batch
from rgb_warp.batched.worlds import DevicePushes
from rgb_warp.config import LoopConfig
from rgb_warp.disturbances import Push, PushSchedule
from rgb_warp.factory import load_setup, make_controller, planner_options
from rgb_warp.loop import run_task
from rgb_warp.metrics import episode_metrics, planner_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.prior import GAIT_PERIOD, POLICY_DT
from rgb_warp.recovery import RecoveryConfig
from rgb_warp.robot import standing_state
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.schedules import PerEpisode, PiecewiseLinear
from rgb_warp.tasks import get_task, lane_change, turn

CONFIG = MPPIConfig(num_samples=8)
WALK = get_task("straight_walk")


@pytest.fixture(scope="module")
def fast_setup(assets):
    return load_setup("fastsac", assets, planner=planner_options("fast"))


def _one_by_one(setup, episodes, kind, config=CONFIG, backend="mujoco", robustness=None):
    runs = []
    for ep in episodes:
        controller = make_controller(setup, ep.task, kind, replace(config, seed=ep.seed), backend,
                                     LoopConfig(mode="sync"), robustness)
        runs.append(run_task(setup.world, controller, ep.task, seed=ep.seed))
        controller.close()
    return runs


def _assert_same(single, batched):
    assert (single.fell, single.fall_time) == (batched.fell, batched.fall_time)
    np.testing.assert_array_equal(single.time, batched.time)
    np.testing.assert_array_equal(single.qpos, batched.qpos)
    np.testing.assert_array_equal(single.q_des, batched.q_des)
    np.testing.assert_array_equal(single.base_lin_vel, batched.base_lin_vel)


def test_a_batch_equals_its_episodes_run_one_by_one(fast_setup):
    """Seeds, lane-change offsets (a per-episode y_des), pushes at a time and at a gait phase, and a fall."""
    lane = lane_change(0.3, at=0.1, over=0.3, duration=0.8)
    episodes = [Episode(lane, 0),
                Episode(lane_change(-0.2, at=0.1, over=0.3, duration=0.8).with_(
                    pushes=(Push.impulse(0.2, 80.0, "left"),)), 1),  # falls
                Episode(lane.with_(pushes=(Push.impulse(0.3, 15.0, "right", phase=0.5),)), 2)]
    single = _one_by_one(fast_setup, episodes, "rgb")
    batch = run_batch(fast_setup, episodes, "rgb", CONFIG, "mujoco")
    assert [s.fell for s in single] == [False, True, False]
    for s, b in zip(single, batch):
        _assert_same(s, b.trajectory)
    assert batch[0].planner.plans == 224 and batch[1].planner.plans < batch[0].planner.plans
    assert np.isfinite(batch[2].planner.ess).all() and batch[2].batch_size == 3


def test_a_batch_carrying_the_correction_equals_its_episodes(fast_setup):
    """MPPIConfig.carry, every joint's share: the batched runner keeps the same share as the sync controller."""
    config = replace(CONFIG, carry=0.5, carry_joints="all")
    episodes = [Episode(replace(WALK, duration=0.3), 6), Episode(replace(WALK, duration=0.3), 7)]
    batch = run_batch(fast_setup, episodes, "rgb", config, "mujoco")
    for single, batched in zip(_one_by_one(fast_setup, episodes, "rgb", config), batch):
        _assert_same(single, batched.trajectory)
    plain = run_batch(fast_setup, episodes[:1], "rgb", CONFIG, "mujoco")[0].trajectory
    assert np.abs(plain.q_des - batch[0].trajectory.q_des).max() > 1e-3  # the carried share changed the targets
    with pytest.raises(ValueError, match="needs warm_start"):
        run_batch(fast_setup, episodes, "rgb", config, "mujoco", warm_start=False)


def test_a_batch_carrying_the_correction_while_standing_equals_its_episodes(fast_setup):
    """carry_when 'standing' in a batch: one episode stands (the share kept), one walks (none: as without carry)."""
    config = replace(CONFIG, carry=0.5, carry_joints="all", carry_when="standing")
    stand = replace(WALK, duration=0.3, command=(0.0, 0.0, 0.0))
    episodes = [Episode(stand, 6), Episode(replace(WALK, duration=0.3), 7)]
    batch = run_batch(fast_setup, episodes, "rgb", config, "mujoco")
    for single, batched in zip(_one_by_one(fast_setup, episodes, "rgb", config), batch):
        _assert_same(single, batched.trajectory)
    plain = run_batch(fast_setup, episodes, "rgb", CONFIG, "mujoco")
    assert np.abs(plain[0].trajectory.q_des - batch[0].trajectory.q_des).max() > 1e-3  # standing: the share kept
    np.testing.assert_array_equal(plain[1].trajectory.q_des, batch[1].trajectory.q_des)  # walking: none


def test_a_pure_rl_batch_follows_each_command_schedule(fast_setup):
    episodes = [Episode(replace(turn(0.5, start=0.1, stop=0.3), duration=0.4), 3),
                Episode(replace(turn(-0.5, start=0.1, stop=0.3), duration=0.4), 4)]
    single = _one_by_one(fast_setup, episodes, "rl")
    batch = run_batch(fast_setup, episodes, "rl")
    for s, b in zip(single, batch):
        _assert_same(s, b.trajectory)
    assert batch[0].planner is None
    yaws = [episode_metrics(b.trajectory, e.task)["final_yaw_deg"] for b, e in zip(batch, episodes)]
    assert yaws[0] > 0 > yaws[1]


def test_squat_batch_of_one_equals_the_sync_controller(fast_setup):
    episode = Episode(replace(get_task("squat"), duration=0.3), 5)
    _assert_same(_one_by_one(fast_setup, [episode], "rgb")[0],
                 run_batch(fast_setup, [episode], "rgb", CONFIG)[0].trajectory)


def test_per_episode_parameters_become_per_rollout_references():
    a, b = PiecewiseLinear((0.0, 1.0), (0.0, 0.4)), PiecewiseLinear((0.0, 1.0), (0.0, -0.2))
    t = torch.tensor([0.0, 0.5, 2.0])
    values = PerEpisode([a, b, 0.1], group=2)(t)
    expected = torch.stack([a(t), a(t), b(t), b(t), torch.full((3,), 0.1), torch.full((3,), 0.1)])
    torch.testing.assert_close(values, expected)
    cost = batched_cost([lane_change(0.3), lane_change(0.3)], 4)
    assert not any(isinstance(v, PerEpisode) for term in cost.terms for v in term.params.values())
    with pytest.raises(ValueError, match="share a reference's knot times"):
        PerEpisode([a, PiecewiseLinear((0.0, 2.0), (0.0, 1.0))], 1)


def test_device_pushes_match_the_host_pushes(model):
    """The pushes of a GPU batch (device tensors) give the single-episode loop's xfrc_applied."""
    pushes = [(Push.impulse(0.1, 30.0, "left"), Push.impulse(0.14, 20.0, "backward", body="torso_link")),
              (), (Push.impulse(0.0, 10.0, "forward", phase=0.5),)]
    datas = [standing_state(model) for _ in pushes]
    for k, d in enumerate(datas):  # different headings: the force turns with the robot
        yaw = 0.4 * k
        d.qpos[3:7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        mujoco.mj_forward(model, d)
    host = [PushSchedule(model, p, POLICY_DT, GAIT_PERIOD) for p in pushes]
    device = DevicePushes(model, pushes, torch.device("cpu"))
    for t in np.arange(0.0, 0.8, 0.02):
        for d, h in zip(datas, host):
            d.time = t
            h.apply(d)
        qpos = torch.as_tensor(np.stack([d.qpos for d in datas]))
        xfrc = device(float(t), qpos)
        expected = np.stack([d.xfrc_applied if h.pushes else np.zeros_like(d.xfrc_applied)
                             for d, h in zip(datas, host)])
        np.testing.assert_allclose(xfrc.numpy(), expected, atol=1e-4)


def test_bad_batches_are_refused(fast_setup):
    walk = replace(get_task("straight_walk"), duration=0.2)
    with pytest.raises(ValueError, match="share a duration"):
        run_batch(fast_setup, [Episode(walk), Episode(replace(walk, duration=0.3))])
    with pytest.raises(ValueError, match="same cost terms"):
        run_batch(fast_setup, [Episode(walk), Episode(replace(get_task("squat"), duration=0.2))])
    with pytest.raises(ValueError, match="prior-in-the-loop"):
        run_batch(fast_setup, [Episode(walk)], planner=MPPIConfig(prior_in_loop=True, horizon=0.1))
    with pytest.raises(ValueError, match="at least one episode"):
        run_batch(fast_setup, [])
    with pytest.raises(ValueError, match="world engine"):
        run_batch(fast_setup, [Episode(walk)], world="bullet")


def test_a_warp_planner_batch_equals_its_episodes_with_the_warp_backend(fast_setup):
    """MuJoCo Warp rollouts (Warp's CPU device here) from E start states: the E x N worlds are independent, so
    a batch of two equals the two single-episode runs exactly."""
    walk = replace(get_task("straight_walk"), duration=0.2)
    episodes = [Episode(walk, 0), Episode(walk.with_(pushes=(Push.impulse(0.05, 20.0, "left"),)), 1)]
    single = _one_by_one(fast_setup, episodes, "rgb", backend="warp")
    for s, b in zip(single, run_batch(fast_setup, episodes, "rgb", CONFIG, "warp", world="mujoco")):
        _assert_same(s, b.trajectory)


def test_warp_worlds_follow_the_mujoco_worlds(fast_setup):
    """The GPU engine's worlds (MuJoCo Warp, float32; Warp's CPU device here) against plain MuJoCo, pure RL with
    a push: the same walk within the engines' difference (float32 vs float64: 0.2 mm after 0.3 s, 2 mm pushed)."""
    walk = replace(get_task("straight_walk"), duration=0.3)
    episodes = [Episode(walk, 0), Episode(walk.with_(pushes=(Push.impulse(0.1, 20.0, "left"),)), 1)]
    host = run_batch(fast_setup, episodes, "rl", world="mujoco")
    warp = run_batch(fast_setup, episodes, "rl", backend="warp", world="warp", device="cpu")
    for h, w in zip(host, warp):
        assert not w.trajectory.fell and w.world == "warp" and w.world_graph_mode == "step"
        np.testing.assert_allclose(w.trajectory.qpos, h.trajectory.qpos, atol=5e-3)
    pushed_y = [r.trajectory.base_pos[-1, 1] - r.trajectory.base_pos[0, 1] for r in warp]
    assert pushed_y[1] > pushed_y[0] + 0.01  # the push moved the second robot left


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
def test_cuda_batch_walks_with_the_plan_captured(fast_setup):
    walk = replace(get_task("straight_walk"), duration=2.0)
    results = run_batch(fast_setup, [Episode(walk, s) for s in range(4)], "rgb", MPPIConfig(), "warp")
    assert {r.world for r in results} == {"warp"} and {r.graph_mode for r in results} == {"plan"}
    for r in results:
        m = episode_metrics(r.trajectory, walk)
        assert not m["fell"] and m["lateral_rmse"] < 0.05 and m["heading_rmse_deg"] < 1.0
        latency = planner_metrics(r)["plan_latency_ms_median"]
        assert 0.0 < latency < 1e3  # timed on the GPU by CUDA events


@pytest.mark.parametrize("model,every,shield", [("world", 1, "step"), ("planner", 3, "step"), ("world", 1, "window")])
def test_a_batch_with_foresight_equals_its_episodes(fast_setup, model, every, shield):
    """Forecasts after a push (rgb_warp.foresight; on the world's model or the planner's, whose timestep differs;
    at every policy step or every third; a shield per step or for the gate's window) decide the same targets in a
    batch as one by one, and decide something: a push to the left too strong for the prior alone makes the gate
    keep the whole correction."""
    recovery = RecoveryConfig(foresight=0.3, foresight_model=model, foresight_every=every, foresight_shield=shield)
    robust = RobustnessConfig(recovery=recovery)
    walk = WALK.with_(duration=0.7)
    episodes = [Episode(walk, 0), Episode(walk.with_(pushes=(Push.impulse(0.2, 60.0, "left"),)), 1),
                Episode(walk.with_(pushes=(Push.impulse(0.25, 40.0, "forward"),)), 2)]
    single = _one_by_one(fast_setup, episodes, "rgb", robustness=robust)
    batch = run_batch(fast_setup, episodes, "rgb", CONFIG, "mujoco", robustness=robust)
    for s, b in zip(single, batch):
        _assert_same(s, b.trajectory)
    blind = RobustnessConfig(recovery=RecoveryConfig(foresight=0.0))
    unforeseen = run_batch(fast_setup, episodes[:2], "rgb", CONFIG, "mujoco", robustness=blind)
    pushed = unforeseen[1].trajectory.q_des
    assert not np.array_equal(pushed, batch[1].trajectory.q_des[:len(pushed)])
    np.testing.assert_array_equal(unforeseen[0].trajectory.q_des, batch[0].trajectory.q_des)  # unpushed: never forecast


def test_a_window_shield_holds_while_the_gate_is_open(fast_setup, monkeypatch):
    """The shields' bookkeeping in both engines, with the forecasts made to say 'the plan falls, the prior does
    not' at the first forecast after the push only: a 'step' shield holds one policy period and forecasts go on;
    a 'window' shield holds until the gate closes, with no forecasts meanwhile. A batch equals its episode."""
    from rgb_warp.foresight import BatchForesight, EpisodeForesight

    calls = []

    def episode_falls(self, data, prior, first_target, planned=None):
        calls.append("episode")
        return len(calls) == 1  # the first (the plan's) forecast falls; the prior's and all later ones do not

    def batch_falls(self, source, needed, prior, clock, first, planned, command_at):
        calls.append("batch")
        first_call = torch.full_like(needed, len(calls) == 1)
        return needed & first_call, torch.zeros_like(needed)

    monkeypatch.setattr(EpisodeForesight, "falls", episode_falls)
    monkeypatch.setattr(BatchForesight, "falls", batch_falls)
    pushed = [Episode(WALK.with_(duration=0.8, pushes=(Push.impulse(0.2, 40.0, "forward"),)), 0)]
    shielded, forecasts = {}, {}
    for shield in ("step", "window"):
        robust = RobustnessConfig(recovery=RecoveryConfig(foresight=0.3, foresight_shield=shield))
        calls.clear()
        single = _one_by_one(fast_setup, pushed, "rgb", robustness=robust)[0]
        episode_calls = len(calls)
        calls.clear()
        batch = run_batch(fast_setup, pushed, "rgb", CONFIG, "mujoco", robustness=robust)[0]
        _assert_same(single, batch.trajectory)
        shielded[shield], forecasts[shield] = batch.stats.shielded_steps, len(calls)
        assert episode_calls == 2 * len(calls) or shield == "window"  # the episode forecasts plan and prior apart
        assert batch.stats.recovery_steps > shielded[shield] > 0
    assert shielded["step"] == round(POLICY_DT / fast_setup.world.opt.timestep)  # one policy period
    assert shielded["window"] > shielded["step"] and forecasts["window"] < forecasts["step"]
