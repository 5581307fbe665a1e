"""Plain-MuJoCo rollouts with mujoco.rollout and a persistent thread pool: the correctness reference."""
from __future__ import annotations

import os

import mujoco
import numpy as np
import torch
from mujoco import rollout as mj_rollout

from rgb_warp.backends.base import Rollout, RolloutBackend, SimState

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


class MujocoBackend(RolloutBackend):
    name = "mujoco"

    def __init__(self, model, num_samples, horizon_steps, device="cpu", nthread: int | None = None):
        super().__init__(model, num_samples, horizon_steps, device)
        self.nthread = nthread or len(os.sched_getaffinity(0)) or 1  # the cores this process may use
        self._pool = mj_rollout.Rollout(nthread=self.nthread)
        self._datas = [mujoco.MjData(model) for _ in range(self.nthread)]
        self._scratch = mujoco.MjData(model)
        self._state_size = mujoco.mj_stateSize(model, STATE_SPEC)
        self._states = np.empty((num_samples, horizon_steps, self._state_size))
        self._controls = np.empty((num_samples, horizon_steps, model.nu))
        self._qpos_slice = slice(1, 1 + model.nq)  # FULLPHYSICS = [time, qpos, qvel, act, ...]
        self._qvel_slice = slice(1 + model.nq, 1 + model.nq + model.nv)
        self._state: SimState | None = None

    def load_state(self, state: SimState) -> None:
        state.validate()
        self._state = state

    def _initial_state(self, state: SimState) -> np.ndarray:
        d = self._scratch
        d.time, d.qpos[:], d.qvel[:], d.act[:] = state.time, state.qpos, state.qvel, state.act
        out = np.empty(self._state_size)
        mujoco.mj_getState(self.model, d, out, STATE_SPEC)
        return out

    def run_loaded(self, targets: torch.Tensor) -> Rollout:
        self._check_targets(targets)
        state = self._state
        if state is None:
            raise RuntimeError("MujocoBackend.run_loaded before load_state")
        self._controls[:] = targets.detach().cpu().numpy()
        self._pool.rollout(
            self.model,
            self._datas,
            self._initial_state(state)[None],
            self._controls,
            initial_warmstart=state.qacc_warmstart[None],
            state=self._states,
        )
        as_torch = lambda x: torch.as_tensor(x, dtype=torch.float32, device=self.device)
        times = state.time + self.timestep * np.arange(1, self.horizon_steps + 1)
        return Rollout(
            qpos=as_torch(self._states[..., self._qpos_slice]),
            qvel=as_torch(self._states[..., self._qvel_slice]),
            targets=targets,
            time=as_torch(times),
            qpos0=as_torch(state.qpos),
            qvel0=as_torch(state.qvel),
            dt=self.timestep,
        )

    def close(self) -> None:
        self._pool.close()
