"""MuJoCo Warp rollouts: nworld = N, the whole horizon as one graph, features read zero-copy by torch.

Per plan: one host->device copy of the start state (a few hundred floats), one broadcast kernel, then T x
(write_ctrl, mjw.step, record_state). Those launches are captured once and replayed: a CUDA graph on a GPU;
on Warp's CPU device (CI) Warp >= 1.17 records them too and replays them in C++, ~8x faster than launching
from Python. Buffer overflows are flagged per world after the rollout (the planner gives those no weight).
"""
from __future__ import annotations

import gc
import threading
import warnings

import mujoco
import numpy as np
import torch
import warp as wp

wp.config.log_level = wp.LOG_WARNING  # no init banner, no line per compiled module (warnings still show)
import mujoco_warp as mjw  # noqa: E402, I001

from rgb_warp import kernels  # noqa: E402
from rgb_warp.backends.base import (  # noqa: E402
    WARP_STREAM_LOCK,
    Rollout,
    RolloutBackend,
    SimState,
    StartStates,
    per_rollout,
)

# Overflows that make a world's physics wrong (solver iteration limits are not among them).
BUFFER_OVERFLOWS = int(
    mjw.OverflowType.NEFC
    | mjw.OverflowType.NJMAX_NNZ
    | mjw.OverflowType.BROADPHASE
    | mjw.OverflowType.NARROWPHASE
    | mjw.OverflowType.CCD
    | mjw.OverflowType.NVMAX
)
# Solver iteration limits: hit on purpose by planner models with few iterations; not a wrong world (see WarpBackend)
QUIET_OVERFLOWS = int(mjw.OverflowType.ITERATIONS | mjw.OverflowType.LS_ITERATIONS)
# Warp's CPU graph replay is not thread-safe (two planner threads replaying at once segfaulted, warp-lang 1.19):
# on the CPU device rollouts of all backends take turns; CUDA graphs launch concurrently.
_CPU_LAUNCH_LOCK = threading.Lock()
ROWS_PER_CONTACT = {mujoco.mjtCone.mjCONE_PYRAMIDAL: 4, mujoco.mjtCone.mjCONE_ELLIPTIC: 3}  # condim 3


def contact_capacity(model: mujoco.MjModel, margin: float = 2.0) -> tuple[int, int]:
    """(nconmax, njmax) per world from the model.

    nconmax: ``margin`` x two contacts per explicit pair (capsule-plane gives two), plus one per colliding geom.
    njmax: a row per frictional dof, limited joint and limited tendon, plus the rows of nconmax contacts."""
    colliding = int(np.sum((model.geom_contype != 0) | (model.geom_conaffinity != 0)))
    nconmax = int(np.ceil(margin * 2 * max(model.npair, 1))) + colliding
    rows = int(np.sum(model.dof_frictionloss > 0)) + int(model.jnt_limited.sum()) + int(model.tendon_limited.sum())
    njmax = rows + ROWS_PER_CONTACT[model.opt.cone] * nconmax
    return nconmax, njmax


def _state_fields(flat: torch.Tensor, sizes: dict[str, int], E: int) -> dict[str, torch.Tensor]:
    """Views [E, size] of a flat state buffer laid out field by field, and the shared time [1] at its end."""
    parts = torch.split(flat, [E * n for n in sizes.values()] + [1])
    views = {name: part.view(E, n) for (name, n), part in zip(sizes.items(), parts)}
    views["time"] = parts[-1]
    return views


def default_device() -> str:
    return "cuda:0" if torch.cuda.is_available() else "cpu"


class WarpBackend(RolloutBackend):
    name = "warp"

    def __init__(
        self,
        model: mujoco.MjModel,
        num_samples: int,
        horizon_steps: int,
        device: str | None = None,
        nconmax: int | None = None,
        njmax: int | None = None,
        use_graph: bool = True,
        solver_early_exit: bool = True,
        chunk_steps: int | None = None,
        num_starts: int = 1,
    ):
        """chunk_steps: the prior-in-the-loop mode's chunk length (a graph per chunk is captured too);
        num_starts: E start states (a batch of episodes), each broadcast to its N / E worlds."""
        device = device or default_device()
        super().__init__(model, num_samples, horizon_steps, device, num_starts)
        wp.init()
        self.wp_device = wp.get_device(f"cuda:{self.device.index or 0}" if self.device.type == "cuda" else "cpu")
        auto_con, auto_j = contact_capacity(model)
        self.nconmax, self.njmax = nconmax or auto_con, njmax or auto_j
        N, T = num_samples, horizon_steps
        with wp.ScopedDevice(self.wp_device):
            self.m = mjw.put_model(model)
            # True: the solver stops at convergence (a CUDA conditional graph node); False: always
            # model.opt.iterations iterations, fewer launches when that count is small
            self.m.opt.graph_conditional = solver_early_exit
            # a planner model with few (line-search) iterations hits the limits on purpose; MuJoCo Warp would
            # printf per world and step from inside the kernel (measured: N 8192 with 4 iterations 62 ms instead
            # of 36 ms; thousands of lines per async episode). The overflow bits are still set; they count as
            # solver limits, not as buffer overflows.
            self.m.opt.warn_overflow = int(self.m.opt.warn_overflow) & ~QUIET_OVERFLOWS
            self.d = mjw.make_data(model, nworld=N, nconmax=self.nconmax, njmax=self.njmax)
        zeros = lambda *shape: torch.zeros(shape, dtype=torch.float32, device=self.device)
        # the start states live in one flat device buffer (field by field, [E, size] each), filled by one copy
        # from one (pinned) host buffer, or straight from device tensors
        E = num_starts
        sizes = {"qpos": model.nq, "qvel": model.nv, "act": model.na, "warmstart": model.nv}
        self._state_flat = zeros(E * sum(sizes.values()) + 1)
        self._state_host = torch.zeros(self._state_flat.shape, pin_memory=self.device.type == "cuda")
        self._state_src = _state_fields(self._state_flat, sizes, E)
        self._state_host_views = _state_fields(self._state_host, sizes, E)
        self._state_copied = torch.cuda.Event() if self.device.type == "cuda" else None
        self._targets = zeros(N, T, model.nu)
        self._qpos = zeros(N, T, model.nq)
        self._qvel = zeros(N, T, model.nv)
        self._wp = {k: wp.from_torch(v) for k, v in self._state_src.items()}
        self._wp_targets = wp.from_torch(self._targets)
        self._wp_qpos, self._wp_qvel = wp.from_torch(self._qpos), wp.from_torch(self._qvel)
        self._overflow = wp.to_torch(self.d.overflow)
        self.solver_niter = wp.to_torch(self.d.solver_niter)  # per world, of the last step (profiling)
        self._time_offsets = self.timestep * torch.arange(1, T + 1, dtype=torch.float32, device=self.device)
        self.graphs: dict[tuple[int, int], object] = {}  # (start, stop) -> Warp graph of those steps
        self._capturing = False  # inside capture_plan's capture: launch the kernels, not a graph
        if use_graph:
            spans = [(0, T)]
            if chunk_steps is not None:
                spans += [(a, min(a + chunk_steps, T)) for a in range(0, T, chunk_steps)]
            self._capture(sorted(set(spans)))

    def _launch_steps(self, start: int, stop: int) -> None:
        """Steps start..stop of the horizon; from the loaded state (a broadcast) when start is 0."""
        N, nu = self.num_samples, self.model.nu
        if start == 0:
            src = self._wp
            wp.launch(kernels.broadcast_state, dim=N, inputs=[src["qpos"], src["qvel"], src["act"],
                      src["warmstart"], src["time"], self.group, self.d.qpos, self.d.qvel, self.d.act,
                      self.d.qacc_warmstart, self.d.time, self.d.overflow])
        width = max(self.model.nq, self.model.nv)
        for t in range(start, stop):
            wp.launch(kernels.write_ctrl, dim=(N, nu), inputs=[self._wp_targets, t, self.d.ctrl])
            mjw.step(self.m, self.d)
            wp.launch(kernels.record_state, dim=(N, width), inputs=[self.d.qpos, self.d.qvel, t, self._wp_qpos,
                      self._wp_qvel])

    def _capture(self, spans: list[tuple[int, int]]) -> None:
        """One graph per span of steps (the whole horizon; or each chunk of the prior-in-the-loop mode)."""
        gc.collect()  # an unreachable older CUDA graph must not be destroyed during this capture
        try:
            with WARP_STREAM_LOCK, wp.ScopedDevice(self.wp_device):
                for start, stop in spans:
                    self._launch_steps(start, stop)  # compile and warm up outside the capture
                    wp.synchronize_device(self.wp_device)
                    with wp.ScopedCapture(device=self.wp_device) as capture:
                        self._launch_steps(start, stop)
                    self.graphs[start, stop] = capture.graph
        except Exception as exc:  # capture can fail for driver/feature reasons: say so, run eagerly
            warnings.warn(f"MuJoCo Warp: graph capture failed on {self.wp_device} ({exc}); the Warp backend runs "
                          f"eagerly (slower)", RuntimeWarning, stacklevel=2)
            self.graphs = {}

    @property
    def graph_mode(self) -> str:
        return "horizon" if self.graphs else "none"

    def capture_plan(self, iterate, generators, reset=None):
        """Capture ``iterate(run)`` (a whole planning iteration: torch and Warp on one stream) as one CUDA graph
        from the loaded state; returns its replay function (giving iterate's outputs), or None on the CPU or if
        the capture fails (said loudly; the horizon graph still serves)."""
        if not self.wp_device.is_cuda:
            return None
        gc.collect()  # an unreachable older graph (a previous planner's) must not be freed mid-capture
        try:
            stream = torch.cuda.Stream(device=self.device)
            stream.wait_stream(torch.cuda.current_stream(self.device))
            with torch.cuda.stream(stream):  # warm-up: lazy inits must not happen during capture
                for _ in range(2):
                    iterate(self.run_loaded)
            torch.cuda.current_stream(self.device).wait_stream(stream)
            graph = torch.cuda.CUDAGraph()
            for generator in generators:  # the seeded noise generators advance on each replay
                graph.register_generator_state(generator)
            wp_stream = wp.stream_from_torch(stream)  # one Warp stream object: it carries the capture state
            # thread_local: other threads' batches or planners go on with their own streams meanwhile
            with WARP_STREAM_LOCK, wp.ScopedStream(wp_stream), \
                    torch.cuda.graph(graph, stream=stream, capture_error_mode="thread_local"):
                wp.capture_begin(stream=wp_stream, force_module_load=False, external=True)
                self._capturing = True
                try:
                    outputs = iterate(self.run_loaded)
                finally:
                    self._capturing = False
                    wp.capture_end(stream=wp_stream)
            if reset is not None:  # the warm-up and capture ran iterate's state updates: undo them
                torch.cuda.current_stream(self.device).wait_stream(stream)
                reset()
        except Exception as exc:
            warnings.warn(f"capturing the planning iteration as one CUDA graph failed ({exc!r}); planning with "
                          f"graph mode '{self.graph_mode}'", RuntimeWarning, stacklevel=2)
            return None

        def replay():
            graph.replay()
            return outputs

        return replay

    def load_state(self, state: SimState) -> None:
        """Copy the plan's start state to the device (the only host->device transfer of a plan)."""
        state.validate()
        self.load_states(StartStates.of(state))

    def load_states(self, states: StartStates) -> None:
        """E start states: host arrays go through the pinned buffer in one copy, device tensors straight into
        the device buffer (no host sync)."""
        self._check_states(states)
        fields = {"qpos": states.qpos, "qvel": states.qvel, "act": states.act, "warmstart": states.qacc_warmstart}
        if all(isinstance(x, torch.Tensor) and x.device == self.device for x in fields.values()):
            for name, x in fields.items():
                self._state_src[name].copy_(x)
            self._state_src["time"].fill_(states.time)
            return
        if self._state_copied is not None:
            self._state_copied.synchronize()  # the last upload has read the host buffer (normally long since)
        host = self._state_host_views
        for name, x in fields.items():
            host[name].copy_(torch.as_tensor(x))
        host["time"].fill_(states.time)
        self._state_flat.copy_(self._state_host, non_blocking=True)
        if self._state_copied is not None:
            self._state_copied.record()

    def run_chunk(self, start: int, targets: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        stop = self._check_chunk(start, targets)
        self._targets[:, start:stop].copy_(targets)
        if self.device.type == "cuda" and self._capturing:
            self._launch_steps(start, stop)  # inside the caller's capture: keep Warp's (capturing) scoped stream
        elif self.device.type == "cuda":
            stream = wp.stream_from_torch(torch.cuda.current_stream(self.device))
            graph = self.graphs.get((start, stop))
            if graph is not None:
                wp.capture_launch(graph, stream=stream)  # by name, see WARP_STREAM_LOCK
            else:
                with WARP_STREAM_LOCK, wp.ScopedStream(stream):
                    self._launch_steps(start, stop)
        else:
            with _CPU_LAUNCH_LOCK, wp.ScopedDevice(self.wp_device):
                self._launch(start, stop)
        return self._qpos[:, stop - 1], self._qvel[:, stop - 1]

    def loaded_rollout(self) -> Rollout:
        src = self._state_src
        return Rollout(
            qpos=self._qpos,
            qvel=self._qvel,
            targets=self._targets,
            time=src["time"] + self._time_offsets,
            qpos0=per_rollout(src["qpos"], self.group),
            qvel0=per_rollout(src["qvel"], self.group),
            overflow=(self._overflow & BUFFER_OVERFLOWS) != 0,
            dt=self.timestep,
        )

    def _launch(self, start: int, stop: int) -> None:
        graph = self.graphs.get((start, stop))
        if graph is not None:
            wp.capture_launch(graph)
        else:
            self._launch_steps(start, stop)
