import math

import mujoco
import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch
from onnx import TensorProto, helper

from rgb_warp.controllers import RLController
from rgb_warp.prior import GaitClock, Policy, PolicyFileError, build_observation, quat_rotate_inverse
from rgb_warp.robot import standing_state


@pytest.mark.parametrize("name", ["fastsac", "ppo"])
def test_torch_matches_onnxruntime(assets, name):
    path = assets.policies[name]
    policy, session = Policy(path), ort.InferenceSession(str(path))
    rng = np.random.default_rng(1)
    random_obs = rng.normal(0, 1, (16, 100)).astype(np.float32)
    real_obs = _real_observations(policy)
    for obs in np.concatenate([random_obs, real_obs]):
        ref = session.run(None, {"actor_obs": obs[None]})[0]
        np.testing.assert_allclose(policy(torch.from_numpy(obs[None])).numpy(), ref, atol=1e-4)
    batched = policy(torch.from_numpy(random_obs)).numpy()  # the torch module takes any batch
    np.testing.assert_allclose(batched[3], session.run(None, {"actor_obs": random_obs[3:4]})[0][0], atol=1e-4)


def _real_observations(policy, steps=60):
    """The observations the policy sees during 1.2 s of closed-loop walking (recorded by a forward hook)."""
    from rgb_warp.robot import build_model, robot_info

    model = build_model(policy.meta.kp, policy.meta.kd)
    info = robot_info(model)
    data = standing_state(model)
    ctrl = RLController(policy, info.q_default, (1.0, 0.0, 0.0), model.opt.timestep)
    ctrl.reset(data)
    observations = []
    hook = policy.module.register_forward_hook(lambda m, inputs, out: observations.append(inputs[0][0].numpy()))
    try:
        for _ in range(steps * 10):
            data.ctrl[:] = ctrl.act(data)
            mujoco.mj_step(model, data)
    finally:
        hook.remove()
    assert len(observations) == steps
    return np.array(observations, dtype=np.float32)


def test_observation_terms_by_hand(info):
    q_default = torch.tensor(info.q_default, dtype=torch.float32)
    qpos = torch.zeros(1, 36)
    half = 0.3  # rotation of 0.6 rad about x
    qpos[0, 3:7] = torch.tensor([math.cos(half), math.sin(half), 0.0, 0.0])
    qpos[0, 7:] = q_default + torch.arange(29) * 0.01
    qvel = torch.zeros(1, 35)
    qvel[0, 0:3] = torch.tensor([5.0, 6.0, 7.0])  # world linear velocity: not observed
    qvel[0, 3:6] = torch.tensor([0.4, -0.8, 1.2])
    qvel[0, 6:] = torch.arange(29) * 0.1
    last = torch.arange(29, dtype=torch.float32)[None] * -0.5
    command = torch.tensor([[0.7, -0.2, 0.3]])
    phase = torch.tensor([[0.5, 0.5 + math.pi]])
    obs = build_observation(qpos, qvel, last, command, phase, q_default)[0]
    assert obs.shape == (100,)
    g = [0.0, -math.sin(0.6), -math.cos(0.6)]  # R_x(0.6)^T (0, 0, -1)
    expected = np.concatenate([
        last[0].numpy(),  # actions
        [0.1, -0.2, 0.3],  # base_ang_vel x 0.25 (body frame = qvel[3:6])
        [0.3],  # command_ang_vel
        [0.7, -0.2],  # command_lin_vel
        [math.cos(0.5), math.cos(0.5 + math.pi)],  # cos_phase
        np.arange(29) * 0.01,  # dof_pos - default
        np.arange(29) * 0.1 * 0.05,  # dof_vel x 0.05
        g,  # projected_gravity
        [math.sin(0.5), math.sin(0.5 + math.pi)],  # sin_phase
    ])
    np.testing.assert_allclose(obs.numpy(), expected, atol=1e-6)


def test_quaternion_convention_against_mujoco():
    rng = np.random.default_rng(3)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    v = rng.normal(size=3)
    expected = np.empty(3)
    neg = np.empty(4)
    mujoco.mju_negQuat(neg, q)
    mujoco.mju_rotVecQuat(expected, v, neg)
    got = quat_rotate_inverse(torch.tensor(q)[None], torch.tensor(v)[None])[0].numpy()
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_gait_clock():
    clock = GaitClock()
    first = clock.update((1.0, 0.0, 0.0))
    np.testing.assert_allclose(first, [2 * math.pi / 50, math.pi + 2 * math.pi / 50 - 2 * math.pi])
    for _ in range(49):
        phase = clock.update((1.0, 0.0, 0.0))
    np.testing.assert_allclose(np.cos(phase), np.cos([0.0, math.pi]), atol=1e-9)  # 1 s period
    np.testing.assert_allclose(clock.update((0.0, 0.0, 0.0)), [math.pi, math.pi])
    np.testing.assert_allclose(clock.update((0.0, 0.005, 0.0)), [math.pi, math.pi])  # below threshold: stand
    np.testing.assert_allclose(clock.update((0.5, 0.0, 0.0)), [0.0, math.pi])  # restart after standing


def _write_policy(path, obs_size=100, act_size=29, meta=None):
    w = helper.make_tensor("w", TensorProto.FLOAT, [act_size, obs_size], np.zeros(act_size * obs_size).tolist())
    node = helper.make_node("Gemm", ["actor_obs", "w"], ["action"], transB=1)
    graph = helper.make_graph(
        [node], "g",
        [helper.make_tensor_value_info("actor_obs", TensorProto.FLOAT, [1, obs_size])],
        [helper.make_tensor_value_info("action", TensorProto.FLOAT, [1, act_size])],
        [w],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    for key, value in (meta or {}).items():
        model.metadata_props.add(key=key, value=value)
    onnx.save(model, path)
    return path


def _meta(n):
    import json

    return {"dof_names": json.dumps([f"j{i}" for i in range(n)]), "kp": json.dumps([1.0] * n),
            "kd": json.dumps([0.1] * n)}


def test_bad_policy_files_are_rejected(tmp_path, info):
    with pytest.raises(PolicyFileError, match="size 90, expected 100"):
        Policy(_write_policy(tmp_path / "a.onnx", obs_size=90, meta=_meta(29)))
    with pytest.raises(PolicyFileError, match="lacks ONNX metadata"):
        Policy(_write_policy(tmp_path / "b.onnx", meta={}))
    with pytest.raises(PolicyFileError, match="outputs 23 actions but its metadata names 29"):
        Policy(_write_policy(tmp_path / "c.onnx", act_size=23, meta=_meta(29)))
    small = Policy(_write_policy(tmp_path / "d.onnx", act_size=23, meta=_meta(23)))
    with pytest.raises(PolicyFileError, match="drives 23 joints but the robot has 29"):
        small.check_robot(info.joint_names)
    renamed = Policy(_write_policy(tmp_path / "e.onnx", meta=_meta(29)))
    with pytest.raises(PolicyFileError, match="joint order differs"):
        renamed.check_robot(info.joint_names)
    (tmp_path / "f.onnx").write_bytes(b"this is not onnx")
    with pytest.raises(PolicyFileError, match="not a readable ONNX file"):
        Policy(tmp_path / "f.onnx")


def test_shipped_policies_fit_the_robot(assets, info):
    for path in assets.policies.values():
        Policy(path).check_robot(info.joint_names)
