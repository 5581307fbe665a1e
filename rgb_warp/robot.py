"""The G1 models, built from one MjSpec: the world model and the planner model.

The joint PD controller lives in the model as actuators, force = kp (ctrl - q) - kd qdot clipped to the effort
limits, so ``ctrl = q_des`` means the same in plain MuJoCo, ``mujoco.rollout`` and MuJoCo Warp.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np

from rgb_warp.assets import Assets, ensure_assets

# Nominal joint pose of the policies (docs/architecture.md, "The policy interface"), by joint-name pattern.
DEFAULT_JOINT_POS = {
    "hip_pitch": -0.312,
    "knee": 0.669,
    "ankle_pitch": -0.363,
    "shoulder_pitch": 0.2,
    "left_shoulder_roll": 0.2,
    "right_shoulder_roll": -0.2,
    "elbow": 0.6,
}
START_HEIGHT = 0.757


@dataclass(frozen=True)
class RobotInfo:
    joint_names: list[str]
    q_default: np.ndarray  # [J]
    effort_limit: np.ndarray  # [J]
    joint_range: np.ndarray  # [J, 2]


def default_joint_pos(joint_names: list[str]) -> np.ndarray:
    q = np.zeros(len(joint_names))
    for i, name in enumerate(joint_names):
        for pattern, value in DEFAULT_JOINT_POS.items():
            if pattern in name:
                q[i] = value
    return q


def _is_visual(geom) -> bool:
    return geom.contype == 0 and geom.conaffinity == 0 and geom.group == 1


def _strip_visuals(spec: mujoco.MjSpec) -> None:
    for geom in [g for g in spec.geoms if _is_visual(g)]:
        spec.delete(geom)
    used = {g.meshname for g in spec.geoms}
    for mesh in [m for m in spec.meshes if m.name not in used]:
        spec.delete(mesh)


def _install_pd_actuators(spec: mujoco.MjSpec, kp: np.ndarray, kd: np.ndarray) -> None:
    """Turn the shipped torque motors into PD actuators with the policy's gains."""
    if len(spec.actuators) != len(kp):
        raise ValueError(f"model has {len(spec.actuators)} actuators but the policy gives {len(kp)} gains")
    for actuator, p, d in zip(spec.actuators, kp, kd):
        effort = np.array(actuator.ctrlrange, dtype=float)  # the motors' ctrlrange is the effort limit
        actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        actuator.gainprm[:3] = [p, 0.0, 0.0]
        actuator.biasprm[:3] = [0.0, -p, -d]
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = effort


def load_spec(
    kp: np.ndarray | None = None,
    kd: np.ndarray | None = None,
    visual: bool = False,
    assets: Assets | None = None,
) -> mujoco.MjSpec:
    """The scene spec. ``kp``/``kd`` given: PD actuators; else the shipped torque motors.

    ``visual=False`` drops the visual-only geoms and their meshes, so no mesh file is needed.
    """
    assets = assets or ensure_assets(meshes=visual)
    if visual and not assets.has_meshes:
        raise FileNotFoundError(f"visual model asked for but no meshes in {assets.mesh_dir}")
    spec = mujoco.MjSpec.from_file(str(assets.scene_xml))
    if not visual:
        _strip_visuals(spec)
    if kp is not None:
        _install_pd_actuators(spec, np.asarray(kp, float), np.asarray(kd, float))
    return spec


def build_model(kp=None, kd=None, visual: bool = False, assets: Assets | None = None) -> mujoco.MjModel:
    return load_spec(kp, kd, visual, assets).compile()


FAST_TIMESTEP = 0.005  # [s] the fast planner model's rollout step: 4 steps over the paper's 0.02 s horizon


@dataclass(frozen=True)
class PlannerModelOptions:
    """How the planner's model may differ from the world's (MPC practice; the world stays the full model)."""

    timestep: float | None = None  # rollout dt; None keeps 0.002 s
    frictionloss: bool = True  # joint dry friction (many constraint rows)
    tendon_limits: bool = True  # the 8 ankle tendon limits
    foot_capsules: tuple[int, ...] | None = None  # which of the 7 foot capsules per foot keep their floor pair
    iterations: int | None = None  # Newton iterations
    ls_iterations: int | None = None  # line-search iterations
    tolerance: float | None = None  # solver early-exit tolerance (the G1 model asks 1e-8)
    geom_contacts: bool = True  # contacts beyond the explicit foot-floor pairs (body-floor, self-collision)
    jacobian: str | None = None  # "dense": MuJoCo Warp picks sparse for nv > 32 (the G1 has 35)
    integrator: str | None = None  # e.g. "implicitfast": PD damping integrated implicitly (coarse dt)
    sensors: bool = False  # the planner reads qpos/qvel only; the G1's accelerometer costs an extra RNE pass
    prune: bool = True  # drop what computes nothing here (same physics, fewer kernel launches): see prune_inert

    @classmethod
    def fast(cls, timestep: float = FAST_TIMESTEP) -> PlannerModelOptions:
        """Lean, only the foot-floor contact pairs, 4 steps of 0.005 s: the GPU planner's model (2.9x faster than
        full on an H100 at N 128, with task metrics at least as good: docs/measurements/history.md)."""
        return replace(cls.lean(timestep), geom_contacts=False)

    @classmethod
    def lean(cls, timestep: float | None = None) -> PlannerModelOptions:
        """The lean model: no frictionloss, no tendon limits, 3 of 7 foot capsules, Newton 4 it."""
        return cls(timestep=timestep, frictionloss=False, tendon_limits=False, foot_capsules=(2, 4, 6),
                   iterations=4, ls_iterations=10)


INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT, "rk4": mujoco.mjtIntegrator.mjINT_RK4}


JACOBIANS = {"dense": mujoco.mjtJacobian.mjJAC_DENSE, "sparse": mujoco.mjtJacobian.mjJAC_SPARSE,
             "auto": mujoco.mjtJacobian.mjJAC_AUTO}


def apply_planner_options(spec: mujoco.MjSpec, options: PlannerModelOptions) -> None:
    if options.timestep is not None:
        spec.option.timestep = options.timestep
    if not options.frictionloss:
        for joint in spec.joints:
            joint.frictionloss = 0.0
    if not options.tendon_limits:
        for tendon in spec.tendons:
            tendon.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    if options.foot_capsules is not None:
        keep = {f"{side}_foot{i}_collision" for side in ("left", "right") for i in options.foot_capsules}
        for pair in list(spec.pairs):
            if "foot" in pair.geomname1 and pair.geomname1 not in keep:
                spec.delete(pair)
        for geom in list(spec.geoms):
            if "_foot" in geom.name and geom.name not in keep:
                spec.delete(geom)
    if options.iterations is not None:
        spec.option.iterations = options.iterations
    if options.ls_iterations is not None:
        spec.option.ls_iterations = options.ls_iterations
    if options.tolerance is not None:
        spec.option.tolerance = options.tolerance
    if not options.geom_contacts:  # explicit <pair>s ignore contype/conaffinity, so the feet keep their contacts
        for geom in spec.geoms:
            geom.contype = geom.conaffinity = 0
    if options.jacobian is not None:
        spec.option.jacobian = JACOBIANS[options.jacobian]
    if options.integrator is not None:
        spec.option.integrator = INTEGRATORS[options.integrator]
    if not options.sensors:
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR
    if options.prune:
        prune_inert(spec, keep_sensors=options.sensors)


def _inert_tendon(tendon) -> bool:
    return (tendon.limited == mujoco.mjtLimited.mjLIMITED_FALSE and not np.any(tendon.stiffness)
            and not np.any(tendon.damping) and tendon.armature == 0 and tendon.frictionloss == 0)


def prune_inert(spec: mujoco.MjSpec, keep_sensors: bool = False) -> None:
    """Remove what changes no planner physics but costs MuJoCo Warp kernel launches every step (~7 us each on a
    GPU at small N): lights; sensors and sites unless sensors are kept; tendons with no limit, spring, damper,
    armature or friction and no actuator on them (the G1's ankle tendons once their limits are off); the
    frictionloss rows and the implicit Euler damping when no joint has friction or damping.
    A test checks that rollouts are unchanged."""
    for light in list(spec.lights):
        spec.delete(light)
    on_tendons = {a.target for a in spec.actuators if a.trntype == mujoco.mjtTrn.mjTRN_TENDON}
    for tendon in list(spec.tendons):
        if _inert_tendon(tendon) and tendon.name not in on_tendons:
            spec.delete(tendon)
    if not keep_sensors:
        for sensor in list(spec.sensors):
            spec.delete(sensor)
        if not spec.tendons:  # a remaining spatial tendon may wrap a site
            for site in list(spec.sites):
                spec.delete(site)
    if all(j.frictionloss == 0 for j in spec.joints) and all(t.frictionloss == 0 for t in spec.tendons):
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS
    if all(not np.any(j.damping) for j in spec.joints):
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP


def build_planner_model(kp, kd, options: PlannerModelOptions | None = None,
                        assets: Assets | None = None) -> mujoco.MjModel:
    """The planner's model: no visual geoms, no sensors, plus the given simplifications (none by default)."""
    spec = load_spec(kp, kd, visual=False, assets=assets)
    apply_planner_options(spec, options or PlannerModelOptions())
    return spec.compile()


def _effort_limit(model: mujoco.MjModel, actuator: int) -> float:
    """Tightest torque bound on an actuator: its force range (PD) or ctrl range (torque motor), and the joint's."""
    joint = model.actuator_trnid[actuator, 0]
    limits = [np.inf]
    if model.actuator_forcelimited[actuator]:
        limits.append(model.actuator_forcerange[actuator, 1])
    elif model.actuator_ctrllimited[actuator] and model.actuator_biastype[actuator] == mujoco.mjtBias.mjBIAS_NONE:
        limits.append(model.actuator_ctrlrange[actuator, 1])
    if model.jnt_actfrclimited[joint]:
        limits.append(model.jnt_actfrcrange[joint, 1])
    return float(min(limits))


def robot_info(model: mujoco.MjModel) -> RobotInfo:
    names = [model.joint(model.actuator_trnid[i, 0]).name for i in range(model.nu)]
    qpos_adr = [model.jnt_qposadr[model.actuator_trnid[i, 0]] for i in range(model.nu)]
    if qpos_adr != list(range(7, 7 + model.nu)):
        raise ValueError("actuator order must equal the qpos order of the joints (qpos[7:])")
    effort = np.array([_effort_limit(model, i) for i in range(model.nu)])
    jrange = np.array([model.jnt_range[model.actuator_trnid[i, 0]] for i in range(model.nu)])
    return RobotInfo(names, default_joint_pos(names), effort, jrange)


def standing_state(model: mujoco.MjModel, data: mujoco.MjData | None = None) -> mujoco.MjData:
    """Default joint pose, pelvis at START_HEIGHT, zero velocity; ctrl holds the default pose."""
    data = data or mujoco.MjData(model)
    mujoco.mj_resetData(model, data)
    q_default = robot_info(model).q_default
    data.qpos[2] = START_HEIGHT
    data.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
    data.qpos[7:] = q_default
    data.ctrl[:] = q_default
    mujoco.mj_forward(model, data)
    return data
