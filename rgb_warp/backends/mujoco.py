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
        self._chunk_states: dict[int, np.ndarray] = {}  # chunk length -> output buffer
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

    def run_chunk(self, start: int, targets: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One mujoco.rollout of the chunk's steps: from the loaded state (start 0, with its warm start) or from
        each rollout's last state (the solver's warm start is not part of the state: it starts cold there)."""
        stop = self._check_chunk(start, targets)
        state = self._state
        if state is None:
            raise RuntimeError("MujocoBackend.run_chunk before load_state")
        controls = np.ascontiguousarray(targets.detach().cpu().numpy(), dtype=float)
        whole = start == 0 and stop == self.horizon_steps  # the open-loop horizon: write straight into the buffer
        states = self._states if whole else self._chunk_states.get(stop - start)
        if states is None:
            states = self._chunk_states[stop - start] = np.empty((self.num_samples, stop - start, self._state_size))
        if start == 0:
            initial, warmstart = self._initial_state(state)[None], state.qacc_warmstart[None]
        else:
            initial, warmstart = self._states[:, start - 1], None
        self._pool.rollout(self.model, self._datas, np.ascontiguousarray(initial), controls,
                           initial_warmstart=warmstart, state=states)
        if not whole:
            self._states[:, start:stop] = states
        self._controls[:, start:stop] = controls
        last = self._as_torch(states[:, -1])
        return last[:, self._qpos_slice], last[:, self._qvel_slice]

    def loaded_rollout(self) -> Rollout:
        state = self._state
        times = state.time + self.timestep * np.arange(1, self.horizon_steps + 1)
        return Rollout(
            qpos=self._as_torch(self._states[..., self._qpos_slice]),
            qvel=self._as_torch(self._states[..., self._qvel_slice]),
            targets=self._as_torch(self._controls),
            time=self._as_torch(times),
            qpos0=self._as_torch(state.qpos),
            qvel0=self._as_torch(state.qvel),
            dt=self.timestep,
        )

    def _as_torch(self, x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(x, dtype=torch.float32, device=self.device)

    def close(self) -> None:
        self._pool.close()
