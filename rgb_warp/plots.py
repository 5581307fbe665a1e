"""PNG figures in the style of the paper's: RL against RGB over time, one file per experiment."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rgb_warp.experiments import Experiment  # noqa: E402
from rgb_warp.loop import Trajectory, yaw_of  # noqa: E402
from rgb_warp.metrics import heading_frame_velocity, moving_average  # noqa: E402

STYLE = {"rl": dict(color="tab:gray", label="pure RL"), "rgb": dict(color="tab:blue", label="RL + MPPI (RGB)")}


def plot_experiment(experiment: Experiment, trajectories: dict[str, Trajectory], out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    if experiment.height_reference is not None:
        return [_plot_height(experiment, trajectories, out_dir)]
    return [_plot_walk(experiment, trajectories, out_dir)]


def _plot_walk(experiment, trajectories, out_dir) -> Path:
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    vx_cmd, vy_cmd, _ = experiment.command
    for kind, traj in trajectories.items():
        t, style = traj.time, STYLE.get(kind, {"label": kind})
        vel = heading_frame_velocity(traj)
        window = int(round(1.0 / (t[1] - t[0])))
        axes[0, 0].plot(t, traj.base_pos[:, 1] - traj.base_pos[0, 1], **style)
        axes[0, 1].plot(t, np.degrees(np.unwrap(yaw_of(traj.base_quat))), **style)
        axes[1, 0].plot(t, vel[:, 0], alpha=0.35, color=style.get("color"))
        axes[1, 0].plot(t, moving_average(vel[:, 0], window), **style)
        axes[1, 1].plot(t, vel[:, 1], alpha=0.35, color=style.get("color"))
        axes[1, 1].plot(t, moving_average(vel[:, 1], window), **style)
    axes[1, 0].axhline(vx_cmd, color="k", ls="--", label="command")
    axes[1, 1].axhline(vy_cmd, color="k", ls="--", label="command")
    titles = ["(a) base lateral position y - y0 [m]", "(b) heading [deg]",
              "(c) forward velocity [m/s] (thin: raw, thick: 1 s mean)", "(d) lateral velocity [m/s]"]
    for ax, title in zip(axes.flat, titles):
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend()
    axes[1, 0].legend()
    fig.suptitle(f"{experiment.name}: command (vx, vy, wz) = {experiment.command}")
    fig.tight_layout()
    path = out_dir / f"{experiment.name}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_height(experiment, trajectories, out_dir) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for kind, traj in trajectories.items():
        ax.plot(traj.time, traj.base_pos[:, 2], **STYLE.get(kind, {"label": kind}))
    t = next(iter(trajectories.values())).time
    ax.plot(t, experiment.height_reference(t), "k--", label="z_des")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("base height [m]")
    ax.set_title(f"{experiment.name}: base-height tracking (reference 0.71-0.78 m)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = out_dir / f"{experiment.name}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
