"""Plain-MuJoCo rollouts with mujoco.rollout and a persistent thread pool: the correctness reference."""
from __future__ import annotations

import os

import mujoco
import numpy as np
import torch
from mujoco import rollout as mj_rollout

from rgb_warp.backends.base import Rollout, RolloutBackend, SimState, StartStates, per_rollout

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


class MujocoBackend(RolloutBackend):
    name = "mujoco"

    def __init__(self, model, num_samples, horizon_steps, device="cpu", nthread: int | None = None,
                 num_starts: int = 1):
        super().__init__(model, num_samples, horizon_steps, device, num_starts)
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
        self._loaded = None  # (time, then per rollout: initial state, warm start, qpos0, qvel0)

    def load_state(self, state: SimState) -> None:
        state.validate()
        self.load_states(StartStates.of(state))

    def load_states(self, states: StartStates) -> None:
        """E start states, each for its group of N / E rollouts (host arrays; validated like load_state)."""
        self._check_states(states)
        host = {k: np.asarray(torch.as_tensor(getattr(states, k)).cpu(), dtype=float)
                for k in ("qpos", "qvel", "act", "qacc_warmstart")}
        for name in ("qpos", "qvel", "act"):
            if not np.all(np.isfinite(host[name])):
                raise FloatingPointError(f"planner was given a non-finite state ({name} has NaN/inf)")
        initial = np.stack([self._initial_state(states.time, q, v, a)
                            for q, v, a in zip(host["qpos"], host["qvel"], host["act"])])
        repeat = lambda x: np.repeat(x, self.group, axis=0)
        qpos0, qvel0 = (per_rollout(torch.from_numpy(host[k]), self.group) for k in ("qpos", "qvel"))
        self._loaded = (states.time, repeat(initial), repeat(host["qacc_warmstart"]), qpos0, qvel0)

    def _initial_state(self, time, qpos, qvel, act) -> np.ndarray:
        d = self._scratch
        d.time, d.qpos[:], d.qvel[:], d.act[:] = time, qpos, qvel, act
        out = np.empty(self._state_size)
        mujoco.mj_getState(self.model, d, out, STATE_SPEC)
        return out

    def run_chunk(self, start: int, targets: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One mujoco.rollout of the chunk's steps: from the loaded state (start 0, with its warm start) or from
        each rollout's last state (the solver's warm start is not part of the state: it starts cold there)."""
        stop = self._check_chunk(start, targets)
        if self._loaded is None:
            raise RuntimeError("MujocoBackend.run_chunk before load_state")
        controls = np.ascontiguousarray(targets.detach().cpu().numpy(), dtype=float)
        whole = start == 0 and stop == self.horizon_steps  # the open-loop horizon: write straight into the buffer
        states = self._states if whole else self._chunk_states.get(stop - start)
        if states is None:
            states = self._chunk_states[stop - start] = np.empty((self.num_samples, stop - start, self._state_size))
        if start == 0:
            _, initial, warmstart, _, _ = self._loaded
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
        time, _, _, qpos0, qvel0 = self._loaded
        times = time + self.timestep * np.arange(1, self.horizon_steps + 1)
        return Rollout(
            qpos=self._as_torch(self._states[..., self._qpos_slice]),
            qvel=self._as_torch(self._states[..., self._qvel_slice]),
            targets=self._as_torch(self._controls),
            time=self._as_torch(times),
            qpos0=self._as_torch(qpos0),
            qvel0=self._as_torch(qvel0),
            dt=self.timestep,
        )

    def _as_torch(self, x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(x, dtype=torch.float32, device=self.device)

    def close(self) -> None:
        self._pool.close()
