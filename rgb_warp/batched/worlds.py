"""E worlds of a batch of episodes, stepped together: plain MuJoCo on the host (the CPU engine, exactly the
single-episode loop's physics) or MuJoCo Warp on the device (one graph per physics step, no host sync)."""
from __future__ import annotations

import contextlib
import gc
import math
import warnings

import mujoco
import numpy as np
import torch

from rgb_warp.backends.base import WARP_STREAM_LOCK, StartStates
from rgb_warp.costs import base_yaw
from rgb_warp.disturbances import Push, PushSchedule
from rgb_warp.prior import GAIT_PERIOD, POLICY_DT

WORLDS = ("mujoco", "warp")  # the worlds' physics engines


class MujocoWorlds:
    """E MjData stepped one after another with mj_step, each with its own pushes (PushSchedule, as the single
    episode loop does); a fallen episode's world is no longer stepped."""

    name = "mujoco"
    graph_mode = "none"

    def __init__(self, model: mujoco.MjModel, starts: list[mujoco.MjData], pushes: list[tuple[Push, ...]],
                 forecast: bool = False):
        """forecast: worlds of forecasts (rgb_warp.foresight), which flag a non-finite state in ``overflowed``
        (a fall of the forecast) instead of raising."""
        self.model, self.forecast = model, forecast
        self.datas = []
        for start in starts:
            data = mujoco.MjData(model)
            copy_state(data, start) if forecast else mujoco.mj_copyData(data, model, start)
            self.datas.append(data)
        self.pushes = [PushSchedule(model, p, POLICY_DT, GAIT_PERIOD) for p in pushes]
        self.device = torch.device("cpu")
        # [E, nq], [E, nv] float64, refreshed row by row as the worlds step (read several times per step)
        self.qpos = torch.from_numpy(np.stack([d.qpos for d in self.datas]))
        self.qvel = torch.from_numpy(np.stack([d.qvel for d in self.datas]))
        self.overflowed = torch.zeros(len(starts), dtype=torch.bool)  # MuJoCo grows its buffers: never, but forecasts

    def load(self, source: MujocoWorlds) -> None:
        """The state of ``source``'s worlds, repeated to fill these, without their pushes (a forecast's start)."""
        for r, data in enumerate(self.datas):
            copy_state(data, source.datas[r % len(source.datas)])
            self.qpos[r], self.qvel[r] = torch.from_numpy(data.qpos), torch.from_numpy(data.qvel)
        self.overflowed.zero_()

    def start_states(self, time: float) -> StartStates:
        return StartStates.from_datas(self.datas, time)

    def step(self, ctrl: torch.Tensor, alive: torch.Tensor, t: float = 0.0) -> None:
        """One physics step of the live episodes (``t``: the batch's time; each world keeps its own)."""
        ctrl = ctrl.cpu().numpy()
        for e in np.flatnonzero(alive.cpu().numpy()):
            data = self.datas[e]
            data.ctrl[:] = ctrl[e]
            self.pushes[e].apply(data)
            mujoco.mj_step(self.model, data)
            self.qpos[e], self.qvel[e] = torch.from_numpy(data.qpos), torch.from_numpy(data.qvel)
            if not np.all(np.isfinite(data.qpos)):
                if not self.forecast:
                    raise FloatingPointError(f"episode {e} of the batch: the world simulation produced a non-finite "
                                             f"state at t = {data.time:.3f} s")
                self.overflowed[e] = True

    def check(self, alive: torch.Tensor) -> None:
        """(Non-finite states are refused as they happen.)"""


def copy_state(dst: mujoco.MjData, src: mujoco.MjData) -> None:
    """What mj_step starts from (a forecast's model may be the planner's, not the source's), without its pushes."""
    dst.time = src.time
    dst.qpos[:], dst.qvel[:], dst.act[:], dst.qacc_warmstart[:] = src.qpos, src.qvel, src.act, src.qacc_warmstart
    dst.xfrc_applied[:] = 0


class DevicePushes:
    """The pushes of E episodes as device tensors: xfrc_applied [E, nbody, 6] at a time, the force turned into
    the heading frame of each push's onset (PushSchedule's rule, without a host round trip)."""

    def __init__(self, model: mujoco.MjModel, pushes: list[tuple[Push, ...]], device: torch.device):
        E, P = len(pushes), max((len(p) for p in pushes), default=0)
        start = np.full((E, P), math.inf)
        stop = np.full((E, P), -math.inf)
        force = np.zeros((E, P, 3))
        body = np.zeros((E, P), dtype=np.int64)
        for e, episode in enumerate(pushes):
            schedule = PushSchedule(model, episode, POLICY_DT, GAIT_PERIOD)  # validates bodies, phases
            for k, push in enumerate(episode):
                start[e, k] = schedule.starts[k]
                stop[e, k] = start[e, k] + push.duration
                force[e, k], body[e, k] = push.force, schedule.bodies[k]
        on = lambda x, dtype=torch.float32: torch.as_tensor(x, dtype=dtype, device=device)
        self.start, self.stop, self.force, self.body = on(start, torch.float64), on(stop, torch.float64), on(force), \
            on(body, torch.long)
        self.onset_yaw = torch.full((E, P), math.nan, device=device)
        self.xfrc = torch.zeros(E, model.nbody, 6, device=device)
        self.rows = torch.arange(E, device=device)
        self.num_pushes = P

    def __call__(self, t: float, qpos: torch.Tensor) -> torch.Tensor | None:
        if self.num_pushes == 0:
            return None
        active = (self.start <= t + 1e-9) & (t + 1e-9 < self.stop)  # [E, P]
        yaw = base_yaw(qpos)[:, None].float()
        self.onset_yaw = torch.where(active & torch.isnan(self.onset_yaw), yaw, self.onset_yaw)
        c, s = torch.cos(self.onset_yaw), torch.sin(self.onset_yaw)
        fx, fy, fz = self.force.unbind(-1)
        world = torch.stack([c * fx - s * fy, s * fx + c * fy, fz], dim=-1) * active[..., None]
        self.xfrc.zero_()
        for k in range(self.num_pushes):
            self.xfrc[self.rows, self.body[:, k], :3] += torch.nan_to_num(world[:, k])
        return self.xfrc


class WarpWorlds:
    """E MuJoCo Warp worlds of the full model; each physics step one graph replay (CUDA, or Warp's CPU graph)."""

    name = "warp"

    def __init__(self, model: mujoco.MjModel, starts: list[mujoco.MjData], pushes: list[tuple[Push, ...]],
                 device: str | None = None):
        from rgb_warp.backends.base import with_index
        from rgb_warp.backends.warp import BUFFER_OVERFLOWS, QUIET_OVERFLOWS, contact_capacity, default_device, mjw, wp

        self.device = with_index(torch.device(device or default_device()))
        self.wp_device = wp.get_device(f"cuda:{self.device.index or 0}" if self.device.type == "cuda" else "cpu")
        E = len(starts)
        nconmax, njmax = contact_capacity(model)
        with wp.ScopedDevice(self.wp_device):
            self.m = mjw.put_model(model)
            self.m.opt.warn_overflow = int(self.m.opt.warn_overflow) & ~QUIET_OVERFLOWS  # (WarpBackend's reason)
            self.d = mjw.make_data(model, nworld=E, nconmax=nconmax, njmax=njmax)
        self._mjw, self._wp = mjw, wp
        self._stream = None  # the Warp stream of torch's current stream, made once
        view = lambda name: wp.to_torch(getattr(self.d, name))
        self._qpos, self._qvel, self._ctrl = view("qpos"), view("qvel"), view("ctrl")
        self._xfrc, self._overflow = view("xfrc_applied"), view("overflow")
        self._act, self._warmstart, self._time = view("act"), view("qacc_warmstart"), view("time")
        self._graph = self._capture()  # before the start states go in: its warm-up step moves the worlds
        rows = lambda name: torch.as_tensor(np.stack([getattr(s, name) for s in starts]), dtype=torch.float32,
                                            device=self.device)
        with torch.no_grad():
            for dst, name in ((self._qpos, "qpos"), (self._qvel, "qvel"), (self._act, "act"),
                              (self._warmstart, "qacc_warmstart"), (self._ctrl, "ctrl")):
                dst.copy_(rows(name))
            self._time.fill_(float(starts[0].time))
            self._xfrc.zero_()
            self._overflow.zero_()
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)  # the copies above ran on torch's stream, forward runs on Warp's
        with wp.ScopedDevice(self.wp_device):
            mjw.forward(self.m, self.d)
            wp.synchronize_device(self.wp_device)
        self._frozen_qpos = self._qpos.clone()
        self._pushes = DevicePushes(model, pushes, self.device)
        self._overflow_mask = BUFFER_OVERFLOWS
        self.overflowed = torch.zeros(E, dtype=torch.bool, device=self.device)
        self.nonfinite = torch.zeros(E, dtype=torch.bool, device=self.device)

    def _capture(self):
        wp = self._wp
        gc.collect()  # an unreachable older graph must not be freed during this capture
        with WARP_STREAM_LOCK, wp.ScopedDevice(self.wp_device):
            self._mjw.step(self.m, self.d)  # compile and warm up outside the capture
            wp.synchronize_device(self.wp_device)
            try:
                with wp.ScopedCapture(device=self.wp_device) as capture:
                    self._mjw.step(self.m, self.d)
                return capture.graph
            except Exception as exc:  # eager steps are slower, never wrong
                warnings.warn(f"MuJoCo Warp worlds: graph capture failed on {self.wp_device} ({exc}); stepping "
                              f"eagerly (slower)", RuntimeWarning, stacklevel=2)
                return None

    @property
    def graph_mode(self) -> str:
        return "step" if self._graph is not None else "none"

    @property
    def qpos(self) -> torch.Tensor:
        return self._qpos

    @property
    def qvel(self) -> torch.Tensor:
        return self._qvel

    def start_states(self, time: float) -> StartStates:
        return StartStates(time, self._qpos, self._qvel, self._act, self._warmstart)

    def load(self, source: WarpWorlds) -> None:
        """The state of ``source``'s worlds, repeated to fill these, without their pushes (a forecast's start)."""
        copies = self._qpos.shape[0] // source.qpos.shape[0]
        with torch.no_grad():
            for dst, src in ((self._qpos, source._qpos), (self._qvel, source._qvel), (self._act, source._act),
                             (self._warmstart, source._warmstart), (self._time, source._time)):
                dst.copy_(src.repeat(copies, *([1] * (src.dim() - 1))))
            self._xfrc.zero_()
            self._overflow.zero_()
            self._frozen_qpos.copy_(self._qpos)
            self.nonfinite.zero_()
            self.overflowed.zero_()

    def step(self, ctrl: torch.Tensor, alive: torch.Tensor, t: float = 0.0) -> None:
        self._ctrl.copy_(ctrl)
        xfrc = self._pushes(t, self._qpos)
        if xfrc is not None:
            self._xfrc.copy_(xfrc)
        with self._wp.ScopedDevice(self.wp_device):
            if self._graph is not None:  # on its stream by name: Warp's current stream is shared by all threads
                self._wp.capture_launch(self._graph, stream=self._warp_stream())
            else:
                with WARP_STREAM_LOCK, self._torch_stream():
                    self._mjw.step(self.m, self.d)
        # a fallen episode's world stands still (its robot lies where it fell; its state stays finite)
        still = alive[:, None]
        self._qpos.copy_(torch.where(still, self._qpos, self._frozen_qpos))
        self._qvel.copy_(torch.where(still, self._qvel, 0.0))
        self._warmstart.copy_(torch.where(still, self._warmstart, 0.0))
        self._frozen_qpos.copy_(self._qpos)
        self.nonfinite |= alive & ~torch.isfinite(self._qpos).all(1)
        self.overflowed |= alive & ((self._overflow & self._overflow_mask) != 0)

    def _warp_stream(self):
        """The Warp stream of torch's current stream (ordered after the torch copies before it; no event per step);
        None on the CPU."""
        if self.device.type != "cuda":
            return None
        torch_stream = torch.cuda.current_stream(self.device)
        if self._stream is None or self._stream[0] != torch_stream.cuda_stream:
            self._stream = (torch_stream.cuda_stream, self._wp.stream_from_torch(torch_stream))
        return self._stream[1]

    def _torch_stream(self):
        """Warp's launches on torch's current stream (eager steps)."""
        stream = self._warp_stream()
        return contextlib.nullcontext() if stream is None else self._wp.ScopedStream(stream, sync_enter=False)

    def check(self, alive: torch.Tensor) -> None:
        """Raise if a live episode's world went non-finite or overflowed its contact buffers (one host sync)."""
        bad, over = self.nonfinite.nonzero().flatten().tolist(), self.overflowed.nonzero().flatten().tolist()
        if bad:
            raise FloatingPointError(f"episodes {bad} of the batch: the world simulation produced a non-finite state")
        if over:
            raise RuntimeError(f"episodes {over} of the batch: a world's contact/constraint buffer overflowed")

