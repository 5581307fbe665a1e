import mujoco
import numpy as np
import pytest

from rgb_warp.controllers import RLController
from rgb_warp.robot import build_model, standing_state


def test_planner_model_has_no_visual_geoms(model, assets):
    world = build_model(visual=True, assets=assets) if assets.has_meshes else None
    assert model.nmesh == 0
    assert not any(model.geom_group[i] == 1 and model.geom_contype[i] == 0 for i in range(model.ngeom))
    if world is not None:
        assert world.nmesh > 0 and world.nbody == model.nbody and world.nv == model.nv
        np.testing.assert_allclose(world.body_mass, model.body_mass)


def test_model_facts(model, info):
    assert model.nu == 29 and model.nq == 36 and model.nv == 35
    assert model.opt.timestep == 0.002 and model.npair == 14 and model.ntendon == 8
    assert model.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON and model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    assert info.joint_names[0] == "left_hip_pitch_joint" and info.joint_names[-1] == "right_wrist_yaw_joint"


def test_pd_actuator_torque_matches_formula(model, policy, info):
    data = standing_state(model)
    rng = np.random.default_rng(0)
    data.qvel[6:] = rng.normal(0, 1.0, model.nu)
    q_des = info.q_default + rng.normal(0, 0.8, model.nu)  # large errors so some torques saturate
    data.ctrl[:] = q_des
    mujoco.mj_forward(model, data)
    expected = policy.meta.kp * (q_des - data.qpos[7:]) - policy.meta.kd * data.qvel[6:]
    expected = np.clip(expected, -info.effort_limit, info.effort_limit)
    assert np.any(np.abs(expected) == info.effort_limit)
    np.testing.assert_allclose(data.actuator_force, expected, rtol=1e-10, atol=1e-9)


def test_episode_with_pd_actuators_matches_explicit_pd(model, policy, info, assets):
    motors = build_model(assets=assets)  # the shipped torque motors
    motor_limit = motors.actuator_ctrlrange[:, 1]
    d_pd, d_tq = standing_state(model), standing_state(motors)
    c_pd = RLController(policy, info.q_default, (1.0, 0.0, 0.0), model.opt.timestep)
    c_tq = RLController(policy, info.q_default, (1.0, 0.0, 0.0), model.opt.timestep)
    c_pd.reset(d_pd), c_tq.reset(d_tq)
    for _ in range(500):  # 1 s of walking
        d_pd.ctrl[:] = c_pd.act(d_pd)
        q_des = c_tq.act(d_tq)
        tau = policy.meta.kp * (q_des - d_tq.qpos[7:]) - policy.meta.kd * d_tq.qvel[6:]
        d_tq.ctrl[:] = np.clip(tau, -motor_limit, motor_limit)
        mujoco.mj_step(model, d_pd)
        mujoco.mj_step(motors, d_tq)
    assert d_pd.qpos[0] > 0.1  # it walked
    np.testing.assert_allclose(d_pd.qpos, d_tq.qpos, atol=1e-6)


def test_lean_planner_model(policy, assets, model):
    from rgb_warp.robot import PlannerModelOptions, build_planner_model

    lean = build_planner_model(policy.meta.kp, policy.meta.kd, PlannerModelOptions.lean(0.004), assets=assets)
    assert lean.opt.timestep == 0.004 and lean.opt.iterations == 4
    assert lean.npair == 6 and lean.dof_frictionloss.max() == 0 and lean.tendon_limited.sum() == 0
    assert lean.nv == model.nv and lean.nu == model.nu
    np.testing.assert_allclose(lean.body_mass, model.body_mass)  # the robot is the same, only contacts thinned
    same = build_planner_model(policy.meta.kp, policy.meta.kd, assets=assets)
    assert same.npair == model.npair and same.opt.timestep == model.opt.timestep


def test_fast_planner_model_and_presets(policy, assets, model):
    """The 'fast' preset: lean, contacts only from the foot-floor pairs, dt 0.005; no planner model has sensors."""
    from rgb_warp.factory import planner_options
    from rgb_warp.robot import build_planner_model

    fast = build_planner_model(policy.meta.kp, policy.meta.kd, planner_options("fast"), assets=assets)
    assert fast.opt.timestep == 0.005 and fast.opt.iterations == 4 and fast.npair == 6
    assert (fast.geom_contype == 0).all() and (fast.geom_conaffinity == 0).all()
    assert fast.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SENSOR
    data = mujoco.MjData(fast)
    data.qpos[:] = model.qpos0
    data.qpos[2] = 0.70  # feet below the floor plane: only the pairs can report these contacts
    mujoco.mj_forward(fast, data)
    assert data.ncon > 0
    assert not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SENSOR  # the world keeps its sensors
    assert planner_options("auto") == planner_options("fast")
    exact = planner_options("full", jacobian="dense", integrator="implicitfast")
    compiled = build_planner_model(policy.meta.kp, policy.meta.kd, exact, assets=assets)
    assert compiled.opt.jacobian == mujoco.mjtJacobian.mjJAC_DENSE
    assert compiled.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    with pytest.raises(ValueError, match="unknown planner model"):
        planner_options("tiny")


@pytest.mark.parametrize("kind", ["full", "fast"])
def test_pruning_keeps_the_planner_physics(policy, assets, kind):
    """prune_inert drops inert tendons, lights, sensors and no-op solver paths: MuJoCo's rollouts stay bitwise equal."""
    from dataclasses import replace

    from rgb_warp.factory import planner_options
    from rgb_warp.robot import build_planner_model

    options = planner_options(kind)
    pruned, kept = (build_planner_model(policy.meta.kp, policy.meta.kd, replace(options, prune=p), assets=assets)
                    for p in (True, False))
    assert pruned.nsensor == 0 and pruned.nlight == 0 and kept.nsensor > 0
    assert pruned.ntendon == (8 if kind == "full" else 0)  # the full model's ankle tendons keep their limits
    states = []
    for m in (pruned, kept):
        data = standing_state(m)
        ctrl = data.ctrl + np.random.default_rng(1).normal(0.0, 0.3, (40, m.nu))  # same noisy targets for both
        for c in ctrl:
            data.ctrl[:] = c
            mujoco.mj_step(m, data)
        states.append(np.concatenate([data.qpos, data.qvel]))
    np.testing.assert_array_equal(states[0], states[1])
