"""Small geometry helpers shared by the world loop, pushes, metrics (numpy) and the robustness rules (torch)."""
from __future__ import annotations

import numpy as np
import torch


def yaw_of(quat_wxyz) -> np.ndarray:
    """Yaw of MuJoCo (w, x, y, z) quaternions (any leading shape)."""
    w, x, y, z = np.moveaxis(np.asarray(quat_wxyz, dtype=float), -1, 0)
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def heading_cos_sin(qpos: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """cos and sin of the pelvis' heading ([E] each) from free-joint qpos [E, nq]. Elementwise arithmetic only (no
    trigonometry): one episode and a batch of them compute the same bits."""
    w, x, y, z = qpos[:, 3], qpos[:, 4], qpos[:, 5], qpos[:, 6]
    forward_x, forward_y = 1 - 2 * (y * y + z * z), 2 * (x * y + w * z)  # the pelvis x axis, horizontal part
    norm = torch.sqrt(forward_x * forward_x + forward_y * forward_y).clamp_min(1e-9)
    return forward_x / norm, forward_y / norm
