"""The RL prior: policy loading (ONNX -> torch), batched observation builder, gait clock, action -> targets.

Interface (docs/architecture.md, "The policy interface"): observation terms concatenated in alphabetical order
of their names, no history; q_target = q_default + 0.25 clip(a, ±100); policy at 50 Hz.
"""
from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnx
import torch

from rgb_warp.onnx_torch import OnnxModule

OBS_SIZE = 100
ACTION_SCALE = 0.25
ACTION_CLIP = 100.0
ANG_VEL_SCALE = 0.25
DOF_VEL_SCALE = 0.05
POLICY_DT = 0.02
GAIT_PERIOD = 1.0
STAND_THRESHOLD = 0.01
# Observation layout in the policy's (alphabetical) order: name -> size.
OBS_TERMS = {
    "actions": 29,
    "base_ang_vel": 3,
    "command_ang_vel": 1,
    "command_lin_vel": 2,
    "cos_phase": 2,
    "dof_pos": 29,
    "dof_vel": 29,
    "projected_gravity": 3,
    "sin_phase": 2,
}


class PolicyFileError(ValueError):
    """The policy file does not fit the robot or the expected interface."""


@dataclass(frozen=True)
class PolicyMeta:
    dof_names: list[str]
    kp: np.ndarray
    kd: np.ndarray
    command_ranges: dict


def _read_meta(model: onnx.ModelProto, path: Path) -> PolicyMeta:
    props = {p.key: p.value for p in model.metadata_props}
    missing = [k for k in ("dof_names", "kp", "kd") if k not in props]
    if missing:
        raise PolicyFileError(f"policy {path} lacks ONNX metadata {missing} (needed: dof_names, kp, kd)")
    meta = PolicyMeta(
        dof_names=list(json.loads(props["dof_names"])),
        kp=np.array(json.loads(props["kp"]), dtype=float),
        kd=np.array(json.loads(props["kd"]), dtype=float),
        command_ranges=json.loads(props.get("command_ranges", "{}")),
    )
    if not (len(meta.dof_names) == len(meta.kp) == len(meta.kd)):
        raise PolicyFileError(
            f"policy {path}: metadata sizes differ: {len(meta.dof_names)} dof_names, {len(meta.kp)} kp, "
            f"{len(meta.kd)} kd"
        )
    return meta


def _io_sizes(model: onnx.ModelProto) -> tuple[int, int]:
    def last_dim(value_info):
        return value_info.type.tensor_type.shape.dim[-1].dim_value

    init = {i.name for i in model.graph.initializer}
    inputs = [i for i in model.graph.input if i.name not in init]
    return last_dim(inputs[0]), last_dim(model.graph.output[0])


class Policy:
    """A pretrained locomotion policy as a batched torch module plus its metadata."""

    def __init__(self, path: str | Path, device: str | torch.device = "cpu"):
        path = Path(path)
        try:
            model = onnx.load(str(path))
        except Exception as exc:  # onnx raises several types for a non-ONNX file
            raise PolicyFileError(f"{path} is not a readable ONNX file: {exc}") from exc
        self.path = path
        self.meta = _read_meta(model, path)
        obs_size, action_size = _io_sizes(model)
        if obs_size != OBS_SIZE:
            raise PolicyFileError(f"policy {path} takes observations of size {obs_size}, expected {OBS_SIZE}")
        if action_size != len(self.meta.dof_names):
            raise PolicyFileError(
                f"policy {path} outputs {action_size} actions but its metadata names {len(self.meta.dof_names)} joints"
            )
        self.device = torch.device(device)
        self.module = OnnxModule(model).to(self.device).eval()

    @property
    def num_joints(self) -> int:
        return len(self.meta.dof_names)

    def check_robot(self, joint_names: list[str]) -> None:
        if len(joint_names) != self.num_joints:
            raise PolicyFileError(
                f"policy {self.path} drives {self.num_joints} joints but the robot has {len(joint_names)} "
                f"actuated joints"
            )
        if list(joint_names) != self.meta.dof_names:
            wrong = [(i, a, b) for i, (a, b) in enumerate(zip(joint_names, self.meta.dof_names)) if a != b]
            raise PolicyFileError(f"policy joint order differs from the robot's: (index, robot, policy) {wrong[:3]}")

    @torch.no_grad()
    def __call__(self, obs: torch.Tensor) -> torch.Tensor:
        return self.module(obs)


def quat_rotate_inverse(quat_wxyz: torch.Tensor, vec: torch.Tensor) -> torch.Tensor:
    """R(q)^T v for MuJoCo (w, x, y, z) quaternions, batched."""
    w, xyz = quat_wxyz[..., :1], quat_wxyz[..., 1:]
    t = 2.0 * torch.cross(xyz, vec, dim=-1)
    return vec - w * t + torch.cross(xyz, t, dim=-1)


def build_observation(
    qpos: torch.Tensor,
    qvel: torch.Tensor,
    last_action: torch.Tensor,
    command: torch.Tensor,
    phase: torch.Tensor,
    q_default: torch.Tensor,
) -> torch.Tensor:
    """[B, 100] policy observation from MuJoCo state (qpos [B,7+J], qvel [B,6+J]), command [B,3] = (vx, vy, wz)."""
    gravity = torch.zeros_like(qpos[:, :3])  # (0, 0, -1) made on the device: capturable in a CUDA graph
    gravity[:, 2] = -1.0
    terms = {
        "actions": last_action,
        "base_ang_vel": qvel[:, 3:6] * ANG_VEL_SCALE,  # free-joint angular velocity is in the body frame
        "command_ang_vel": command[:, 2:3],
        "command_lin_vel": command[:, 0:2],
        "cos_phase": torch.cos(phase),
        "dof_pos": qpos[:, 7:] - q_default,
        "dof_vel": qvel[:, 6:] * DOF_VEL_SCALE,
        "projected_gravity": quat_rotate_inverse(qpos[:, 3:7], gravity),
        "sin_phase": torch.sin(phase),
    }
    return torch.cat([terms[name] for name in OBS_TERMS], dim=-1)


def action_to_target(action: torch.Tensor, q_default: torch.Tensor) -> torch.Tensor:
    return q_default + ACTION_SCALE * action.clamp(-ACTION_CLIP, ACTION_CLIP)


def is_standing(command) -> bool:
    vx, vy, wz = (float(c) for c in command)
    return math.hypot(vx, vy) < STAND_THRESHOLD and abs(wz) < STAND_THRESHOLD


def planar_speed(command: torch.Tensor) -> torch.Tensor:
    """[E] the commanded walking speed |(vx, vy)| of each row of command [E, 3] (torch, on its device)."""
    return torch.hypot(command[:, 0], command[:, 1])


def standing_mask(command: torch.Tensor) -> torch.Tensor:
    """[E] bool: is_standing for each row of command [E, 3] (torch, on its device)."""
    return (planar_speed(command) < STAND_THRESHOLD) & (command[:, 2].abs() < STAND_THRESHOLD)


class GaitClock:
    """Two-foot phase [left, right]; advances 2π/50 per policy step, parks at [π, π] while standing."""

    def __init__(self):
        self.phase = np.array([0.0, math.pi])
        self._standing = False

    def update(self, command) -> np.ndarray:
        if is_standing(command):
            self.phase = np.array([math.pi, math.pi])
            self._standing = True
        elif self._standing:
            self.phase = np.array([0.0, math.pi])
            self._standing = False
        else:
            step = 2.0 * math.pi * POLICY_DT / GAIT_PERIOD
            self.phase = np.mod(self.phase + step + math.pi, 2.0 * math.pi) - math.pi
        return self.phase.copy()

    def copy(self) -> GaitClock:
        twin = GaitClock()
        twin.phase, twin._standing = self.phase.copy(), self._standing
        return twin


class BatchGaitClock:
    """GaitClock for E episodes on a device, each with its own command: the same float64 arithmetic (fmod as
    np.mod computes it), so one episode and a batch get the same phases."""

    def __init__(self, num_episodes: int, device):
        self.phase = torch.tensor([0.0, math.pi], dtype=torch.float64, device=device).repeat(num_episodes, 1)
        self.standing = torch.zeros(num_episodes, dtype=torch.bool, device=device)

    def update(self, command: torch.Tensor) -> torch.Tensor:
        """command [E, 3] float64 -> phase [E, 2] float64 after this policy step."""
        standing = standing_mask(command)
        step = 2.0 * math.pi * POLICY_DT / GAIT_PERIOD
        advanced = torch.fmod(self.phase + step + math.pi, 2.0 * math.pi)
        advanced = torch.where(advanced < 0, advanced + 2.0 * math.pi, advanced) - math.pi
        parked = torch.full_like(self.phase, math.pi)
        restarted = torch.stack([torch.zeros_like(self.phase[:, 0]), parked[:, 1]], dim=-1)
        self.phase = torch.where(standing[:, None], parked, torch.where(self.standing[:, None], restarted, advanced))
        self.standing = standing
        return self.phase


class PriorController:
    """Pure RL: gait clock + observation + policy -> joint targets, for one robot (batch 1)."""

    def __init__(self, policy: Policy, q_default: np.ndarray):
        self.policy = policy
        self.q_default = torch.as_tensor(q_default, dtype=torch.float32, device=policy.device)
        self.clock = GaitClock()
        self.last_action = torch.zeros(1, policy.num_joints, device=policy.device)

    def targets(self, qpos: np.ndarray, qvel: np.ndarray, command, offset=None) -> np.ndarray:
        """Advance the clock one policy step and return q_target [J] for the current state. ``offset``: added to
        the command the policy sees (a planner's refinement), not to the one that drives the gait clock."""
        phase = self.clock.update(command)
        seen = np.asarray(command, dtype=float) if offset is None else np.asarray(command, dtype=float) + offset
        as_row = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float32, device=self.policy.device)[None]
        obs = build_observation(
            as_row(qpos), as_row(qvel), self.last_action, as_row(seen), as_row(phase), self.q_default
        )
        self.last_action = self.policy(obs)
        return action_to_target(self.last_action, self.q_default)[0].cpu().numpy()

    def copy(self) -> PriorController:
        """A copy that steps on without touching this one (it shares the policy; last_action is replaced, never
        written in place)."""
        twin = copy.copy(self)
        twin.clock = self.clock.copy()
        return twin
