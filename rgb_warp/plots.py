"""PNG figures in the style of the paper's: RL against RGB over time, one file per task."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rgb_warp.geometry import yaw_of  # noqa: E402
from rgb_warp.loop import Trajectory  # noqa: E402
from rgb_warp.metrics import heading_frame_velocity, moving_average, task_references  # noqa: E402
from rgb_warp.prior import GAIT_PERIOD, POLICY_DT  # noqa: E402
from rgb_warp.tasks import Task  # noqa: E402

STYLE = {"rl": dict(color="tab:gray", label="pure RL"), "rgb": dict(color="tab:blue", label="RL + MPPI (RGB)")}


def plot_task(task: Task, trajectories: dict[str, Trajectory], out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    plot = _plot_height if task.plot == "height" else _plot_walk
    return [plot(task, trajectories, out_dir)]


def _plot_walk(task, trajectories, out_dir) -> Path:
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    refs = None
    for kind, traj in trajectories.items():
        t, style = traj.time, STYLE.get(kind, {"label": kind})
        refs = task_references(traj, task)
        vel = heading_frame_velocity(traj)
        window = int(round(1.0 / (t[1] - t[0])))
        axes[0, 0].plot(t, traj.base_pos[:, 1] - traj.base_pos[0, 1], **style)
        axes[0, 1].plot(t, np.degrees(np.unwrap(yaw_of(traj.base_quat))), **style)
        axes[1, 0].plot(t, vel[:, 0], alpha=0.35, color=style.get("color"))
        axes[1, 0].plot(t, moving_average(vel[:, 0], window), **style)
        axes[1, 1].plot(t, vel[:, 1], alpha=0.35, color=style.get("color"))
        axes[1, 1].plot(t, moving_average(vel[:, 1], window), **style)
    if refs is not None:
        t = next(iter(trajectories.values())).time
        y0 = next(iter(trajectories.values())).base_pos[0, 1]
        axes[0, 0].plot(t, refs["y"] - y0, "k:", label="reference")
        axes[0, 1].plot(t, np.degrees(refs["yaw"]), "k:", label="reference")
        axes[1, 0].plot(t, refs["command"][:, 0], "k--", label="command")
        axes[1, 1].plot(t, refs["command"][:, 1], "k--", label="command")
    for push in task.pushes:
        start = push.start_time(POLICY_DT, GAIT_PERIOD)
        for ax in axes.flat:
            ax.axvspan(start, start + push.duration, color="tab:red", alpha=0.2)
    titles = ["(a) base lateral position y - y0 [m]", "(b) heading [deg]",
              "(c) forward velocity [m/s] (thin: raw, thick: 1 s mean)", "(d) lateral velocity [m/s]"]
    for ax, title in zip(axes.flat, titles):
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend()
    axes[1, 0].legend()
    fig.suptitle(f"{task.name}: command (vx, vy, wz) = {task.command.first()}")
    fig.tight_layout()
    path = out_dir / f"{task.name}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_height(task, trajectories, out_dir) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for kind, traj in trajectories.items():
        ax.plot(traj.time, traj.base_pos[:, 2], **STYLE.get(kind, {"label": kind}))
    traj = next(iter(trajectories.values()))
    ax.plot(traj.time, task_references(traj, task)["z"], "k--", label="z_des")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("base height [m]")
    ax.set_title(f"{task.name}: base-height tracking")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = out_dir / f"{task.name}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
