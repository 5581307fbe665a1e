"""Task metrics of one episode; the keys are the JSON keys documented in the README."""
from __future__ import annotations

import numpy as np

from rgb_warp.experiments import Experiment
from rgb_warp.loop import Trajectory, yaw_of


def _rmse(x) -> float:
    x = np.asarray(x)
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average (shorter windows at the start)."""
    c = np.cumsum(np.insert(np.asarray(x, float), 0, 0.0))
    n = np.arange(1, len(x) + 1)
    lo = np.maximum(n - window, 0)
    return (c[n] - c[lo]) / (n - lo)


def heading_frame_velocity(traj: Trajectory) -> np.ndarray:
    """Base linear velocity [S, 2] in the yaw-aligned frame (forward, lateral), which the command refers to."""
    yaw = yaw_of(traj.base_quat)
    c, s = np.cos(yaw), np.sin(yaw)
    vx, vy = traj.base_lin_vel[:, 0], traj.base_lin_vel[:, 1]
    return np.stack([c * vx + s * vy, -s * vx + c * vy], axis=-1)


def episode_metrics(traj: Trajectory, experiment: Experiment) -> dict:
    dt = float(traj.time[1] - traj.time[0]) if len(traj.time) > 1 else 0.002
    window = max(1, int(round(1.0 / dt)))
    yaw = np.unwrap(yaw_of(traj.base_quat))
    y = traj.base_pos[:, 1]
    vel = heading_frame_velocity(traj)
    vx_cmd, vy_cmd, _ = experiment.command
    heading_err = yaw - 0.0  # the experiments command a fixed heading of zero
    m = {
        "experiment": experiment.name,
        "fell": traj.fell,
        "fall_time": traj.fall_time,
        "duration": float(traj.time[-1] - traj.time[0] + dt),
        "final_x": float(traj.base_pos[-1, 0]),
        "final_y": float(traj.base_pos[-1, 1]),
        "final_yaw_deg": float(np.degrees(yaw[-1])),
        "lateral_rmse": _rmse(y - y[0]),
        "vx_rmse": _rmse(vel[:, 0] - vx_cmd),
        "vy_rmse": _rmse(vel[:, 1] - vy_cmd),
        "vx_rmse_1s": _rmse(moving_average(vel[:, 0], window) - vx_cmd),
        "vy_rmse_1s": _rmse(moving_average(vel[:, 1], window) - vy_cmd),
        "mean_vx": float(np.mean(vel[:, 0])),
        "heading_drift_deg": float(np.degrees(yaw[-1] - yaw[0])),
        "heading_rmse_deg": float(np.degrees(_rmse(heading_err))),
        "mean_height": float(np.mean(traj.base_pos[:, 2])),
    }
    if experiment.height_reference is not None:
        err = traj.base_pos[:, 2] - experiment.height_reference(traj.time)
        m["height_rmse"] = _rmse(err)
        m["height_max_err"] = float(np.max(np.abs(err)))
    return m
