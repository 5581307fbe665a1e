"""Warp kernels of the MuJoCo Warp rollout backend (importable as rgb_warp.kernels)."""
from rgb_warp.kernels.rollout import broadcast_state, record_state, write_ctrl

__all__ = ["broadcast_state", "record_state", "write_ctrl"]
