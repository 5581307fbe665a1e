"""Offscreen MP4 of an episode (world model with meshes) and replay in MuJoCo's passive viewer."""
from __future__ import annotations

import os
import time
from pathlib import Path

import mujoco
import numpy as np

from rgb_warp.loop import Trajectory

FPS = 30


class RenderUnavailable(RuntimeError):
    """No OpenGL context, no display or no video writer: the message says which."""


def _tracking_camera(model: mujoco.MjModel) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = model.body("pelvis").id
    cam.distance, cam.azimuth, cam.elevation = 3.0, 120.0, -15.0
    return cam


def frame_indices(traj: Trajectory, fps: int = FPS) -> np.ndarray:
    times = np.arange(traj.time[0], traj.time[-1], 1.0 / fps)
    return np.searchsorted(traj.time, times).clip(0, len(traj.time) - 1)


def write_video(model: mujoco.MjModel, traj: Trajectory, path: Path, width: int = 640, height: int = 480) -> Path:
    """Render ``traj`` with ``model`` (the world model, meshes kept) to an MP4 at 30 fps."""
    try:
        import imageio.v2 as imageio
    except ImportError as exc:
        raise RenderUnavailable("video needs imageio with ffmpeg: pip install 'imageio[ffmpeg]'") from exc
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:  # no GL context (headless without EGL/OSMesa)
        raise RenderUnavailable(f"no OpenGL context for offscreen rendering (MUJOCO_GL="
                                f"{os.environ.get('MUJOCO_GL')}): {exc}") from exc
    data, cam = mujoco.MjData(model), _tracking_camera(model)
    path.parent.mkdir(parents=True, exist_ok=True)
    with imageio.get_writer(path, fps=FPS, macro_block_size=1) as writer:
        for i in frame_indices(traj):
            data.qpos[:] = traj.qpos[i]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=cam)
            writer.append_data(renderer.render())
    renderer.close()
    return path


def replay_in_viewer(model: mujoco.MjModel, traj: Trajectory) -> None:
    """Replay at real time in MuJoCo's passive viewer (needs a display)."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise RenderUnavailable("no display for MuJoCo's viewer (DISPLAY is not set)")
    import mujoco.viewer

    data = mujoco.MjData(model)
    with mujoco.viewer.launch_passive(model, data) as viewer:
        start = time.perf_counter()
        for i in frame_indices(traj, fps=60):
            if not viewer.is_running():
                break
            data.qpos[:] = traj.qpos[i]
            mujoco.mj_forward(model, data)
            viewer.sync()
            lag = (traj.time[i] - traj.time[0]) - (time.perf_counter() - start)
            if lag > 0:
                time.sleep(lag)
