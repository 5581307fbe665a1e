"""Small numpy geometry helpers shared by the world loop, pushes and metrics."""
from __future__ import annotations

import numpy as np


def yaw_of(quat_wxyz) -> np.ndarray:
    """Yaw of MuJoCo (w, x, y, z) quaternions (any leading shape)."""
    w, x, y, z = np.moveaxis(np.asarray(quat_wxyz, dtype=float), -1, 0)
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
