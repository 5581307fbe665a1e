"""Task metrics of one episode; the keys are the JSON keys documented in the README."""
from __future__ import annotations

import numpy as np

from rgb_warp.controllers import AsyncRGB, RGBController, SyncRGB
from rgb_warp.geometry import yaw_of
from rgb_warp.loop import Trajectory
from rgb_warp.prior import POLICY_DT
from rgb_warp.tasks import Task, reference_at


def _rmse(x) -> float:
    x = np.asarray(x)
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average (shorter windows at the start)."""
    c = np.cumsum(np.insert(np.asarray(x, float), 0, 0.0))
    n = np.arange(1, len(x) + 1)
    lo = np.maximum(n - window, 0)
    return (c[n] - c[lo]) / (n - lo)


def lateral_split(error: np.ndarray, window: int) -> dict:
    """The lateral error as the gait's sway (the error minus its centred 1 s average) and the slow drift (that
    average), RMSE of each over the episode's interior (half a window in from each end; NaN if too short)."""
    if len(error) <= window:
        return {"lateral_sway_rmse": float("nan"), "lateral_drift_rmse": float("nan")}
    average = np.convolve(error, np.ones(window) / window, mode="same")
    inner = slice(window // 2, len(error) - window // 2)
    return {"lateral_sway_rmse": _rmse((error - average)[inner]), "lateral_drift_rmse": _rmse(average[inner])}


def heading_frame_velocity(traj: Trajectory) -> np.ndarray:
    """Base linear velocity [S, 2] in the yaw-aligned frame (forward, lateral), which the command refers to."""
    yaw = yaw_of(traj.base_quat)
    c, s = np.cos(yaw), np.sin(yaw)
    vx, vy = traj.base_lin_vel[:, 0], traj.base_lin_vel[:, 1]
    return np.stack([c * vx + s * vy, -s * vx + c * vy], axis=-1)


def task_references(traj: Trajectory, task: Task) -> dict[str, np.ndarray]:
    """The task's references at the trajectory's times: y (lateral_position's y_des, else the start y), yaw
    (heading's yaw_des, else 0), the command (vx, vy, wz) and, where the task has one, the base height z_des."""
    t = traj.time
    refs = {
        "y": reference_at(task.param("lateral_position", "y_des"), t, traj.base_pos[0, 1]),
        "yaw": reference_at(task.param("heading", "yaw_des"), t, 0.0),
        "command": np.array([task.command(ti) for ti in t]) if len(t) else np.zeros((0, 3)),
    }
    if "base_height" in task.costs:
        refs["z"] = reference_at(task.param("base_height", "z_des"), t, 0.0)
    return refs


def episode_metrics(traj: Trajectory, task: Task) -> dict:
    dt = float(traj.time[1] - traj.time[0]) if len(traj.time) > 1 else 0.002
    window = max(1, int(round(1.0 / dt)))
    yaw = np.unwrap(yaw_of(traj.base_quat))
    y = traj.base_pos[:, 1]
    vel = heading_frame_velocity(traj)
    refs = task_references(traj, task)
    vx_cmd, vy_cmd = refs["command"][:, 0], refs["command"][:, 1]
    m = {
        "experiment": task.name,
        "fell": traj.fell,
        "fall_time": traj.fall_time,
        "duration": float(traj.time[-1] - traj.time[0] + dt),
        "final_x": float(traj.base_pos[-1, 0]),
        "final_y": float(traj.base_pos[-1, 1]),
        "final_yaw_deg": float(np.degrees(yaw[-1])),
        "lateral_rmse": _rmse(y - refs["y"]),
        **lateral_split(y - refs["y"], window),
        "vx_rmse": _rmse(vel[:, 0] - vx_cmd),
        "vy_rmse": _rmse(vel[:, 1] - vy_cmd),
        "vx_rmse_1s": _rmse(moving_average(vel[:, 0], window) - vx_cmd),
        "vy_rmse_1s": _rmse(moving_average(vel[:, 1], window) - vy_cmd),
        "mean_vx": float(np.mean(vel[:, 0])),
        "heading_drift_deg": float(np.degrees(yaw[-1] - yaw[0])),
        "heading_rmse_deg": float(np.degrees(_rmse(yaw - refs["yaw"]))),
        "mean_height": float(np.mean(traj.base_pos[:, 2])),
        "target_step_rms": target_step_rms(traj.q_des, dt),
    }
    if "z" in refs:
        err = traj.base_pos[:, 2] - refs["z"]
        m["height_rmse"] = _rmse(err)
        m["height_max_err"] = float(np.max(np.abs(err)))
    return m


def target_step_rms(q_des: np.ndarray, dt: float) -> float:
    """[rad] RMS over joints and policy periods (20 ms) of how far the executed joint targets [S, J] moved in one
    period: how smooth the commands a robot's joints get are."""
    stride = max(1, int(round(POLICY_DT / dt)))
    return _rmse(np.diff(np.asarray(q_des)[::stride], axis=0))


def episode_record(traj: Trajectory, task: Task, agent, **labels) -> dict:
    """Everything run_warp.py and the suite report of one episode (``agent``: the controller that ran it): task
    metrics, planner figures, timing, and ``labels`` (controller kind, seed, ...)."""
    record = episode_metrics(traj, task)
    record.update(planner_metrics(agent))
    record.update(labels)
    record.update({"wall_time_s": traj.wall_time, "real_time_factor": traj.real_time_factor,
                   "act_ms_p99": float(np.percentile(traj.act_time, 99) * 1e3) if len(traj.act_time) else float("nan"),
                   "act_ms_max": float(traj.act_time.max() * 1e3) if len(traj.act_time) else float("nan")})
    return record


def _cycle_metrics(cycles: list[tuple[float, float, float]]) -> dict:
    """Mean wall time of a planner thread's cycle and of its parts: waiting for a newer world state, the plan
    (with its warm start), and the host-side rest (hand-over)."""
    if not cycles:
        return {}
    wait, plan, cycle = (np.array(c) * 1e3 for c in zip(*cycles))
    return {"planner_cycle_ms_mean": float(cycle.mean()), "planner_wait_ms_mean": float(wait.mean()),
            "planner_host_ms_mean": float((cycle - wait - plan).mean())}


def _percentiles(prefix: str, values_ms: np.ndarray) -> dict:
    nan = float("nan")
    return {f"{prefix}_mean": float(values_ms.mean()) if values_ms.size else nan,
            f"{prefix}_median": float(np.median(values_ms)) if values_ms.size else nan,
            f"{prefix}_p95": float(np.percentile(values_ms, 95)) if values_ms.size else nan}


def planner_metrics(controller) -> dict:
    """Planner figures of an RGB episode (``controller``: an RGBController, or a batched episode's
    EpisodeResult; empty for pure RL)."""
    if isinstance(controller, RGBController):
        backend, graph_mode = controller.planner.backend.name, controller.planner.graph_mode
    elif getattr(controller, "planner", None) is not None:  # a batched episode's EpisodeResult
        backend, graph_mode = controller.backend, controller.graph_mode
    else:
        return {}
    s = controller.stats
    planner = controller.planner_stats()
    extra = {}
    if isinstance(controller, AsyncRGB) and len(s.plan_done_wall) > 1:
        rates = 1.0 / np.diff(s.plan_done_wall)
        stale = np.array(s.staleness) * 1e3
        extra = {
            "update_rate_hz_mean": float(len(s.plan_done_wall) - 1) / (s.plan_done_wall[-1] - s.plan_done_wall[0]),
            "update_rate_hz_median": float(np.median(rates)),
            "update_rate_hz_p5": float(np.percentile(rates, 5)),
            "staleness_ms_mean": float(stale.mean()) if stale.size else float("nan"),
            "staleness_ms_p95": float(np.percentile(stale, 95)) if stale.size else float("nan"),
            "stale_fraction": s.stale_steps / max(1, len(s.staleness)),
            "plan_delay_ms_mean": float(np.mean(s.plan_delays) * 1e3) if s.plan_delays else float("nan"),
            "predicted_ms_mean": float(np.mean(s.predicted_delays) * 1e3) if s.predicted_delays else 0.0,
            "planner_threads": len(controller.planners),
            **_cycle_metrics(s.planner_cycles),
            "superseded_plans": s.superseded_plans,
        }
    elif isinstance(controller, SyncRGB) and controller.plan_delay > 0:  # the simulated delay of --plan-delay
        extra = {"plan_delay_ms": controller.plan_delay * 1e3, "delay_compensated": controller.predictor is not None,
                 "planner_threads": controller.planners_in_flight}
    return {
        **extra,
        "plans": planner.plans,
        "recovery_steps": s.recovery_steps,
        "shielded_steps": s.shielded_steps,
        **_percentiles("plan_latency_ms", np.array(s.plan_latencies) * 1e3),
        "ess_median": float(np.median(planner.ess)) if planner.ess else float("nan"),
        "sigma_scale_median": float(np.median(planner.sigma_scale)) if planner.sigma_scale else float("nan"),
        "diverged_rollouts": planner.diverged_rollouts,
        "all_diverged_events": planner.all_diverged_events,
        "overflowed_rollouts": planner.overflowed_rollouts,
        "backend": backend,
        "graph_mode": graph_mode,
    }
