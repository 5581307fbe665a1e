"""The prior inside the rollouts (closed-loop prior mode).

Every rollout runs the policy on its own simulated state at the policy's rate (0.02 s); the sampled knots are
residuals added to the policy's targets. The un-perturbed sample is the pure prior, rolled out closed loop, so a
long horizon (0.1-0.5 s) does not diverge: the policy keeps each rollout walking. The horizon is rolled out in
chunks of one policy period; between chunks the batched policy reads the rollouts' last states (device tensors:
on a GPU the whole plan, policy calls included, is one CUDA graph).
"""
from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from rgb_warp.prior import POLICY_DT, Policy, action_to_target, build_observation

COMMAND_CHANNELS = 3  # (vx, vy, wz): the command-offset channels after the joints in a knot


@dataclass(frozen=True)
class PriorContext:
    """The world's prior at a plan's start, as the rollouts' policy needs it.

    last_action: [J] the action behind the current target (the next observation's ``actions`` term);
    phases: [C-1, 2], commands: [C-1, 3]: the gait clock and command of each later policy step in the horizon."""

    last_action: np.ndarray
    phases: np.ndarray
    commands: np.ndarray

    def flat(self) -> np.ndarray:
        return np.concatenate([np.ravel(self.last_action), np.ravel(self.phases), np.ravel(self.commands)])


def policy_steps(horizon: float) -> int:
    """C: how many policy periods a horizon spans (the first one's target is the world's own)."""
    return max(1, math.ceil(horizon / POLICY_DT - 1e-9))


def chunk_steps(timestep: float) -> int:
    """Physics steps of the planner's model per policy period; the period must be a whole number of them."""
    steps = round(POLICY_DT / timestep)
    if steps < 1 or abs(steps * timestep - POLICY_DT) > 1e-9:
        raise ValueError(f"the prior-in-the-loop mode needs a planner timestep that divides the policy period "
                         f"{POLICY_DT} s; got {timestep} s")
    return steps


class RolloutPrior:
    """The policy batched over N rollouts, with each rollout's own last action (device buffers, never
    reallocated: they may live in a CUDA graph)."""

    def __init__(self, policy: Policy, q_default, num_samples: int, device: str | torch.device,
                 row_by_row: bool = False):
        """row_by_row: one policy call per row, which rounds exactly as the world's single-robot prior does (a
        batched CPU matrix product rounds differently, ~1e-6): a CPU batch of episodes then equals the episodes
        run one by one, bit for bit."""
        self.device = torch.device(device)
        self.row_by_row = row_by_row
        self.module = copy.deepcopy(policy.module).to(self.device).eval()
        self.q_default = torch.as_tensor(np.asarray(q_default), dtype=torch.float32, device=self.device)
        self.num_joints = policy.num_joints
        self.last_action = torch.zeros(num_samples, self.num_joints, device=self.device)

    def context_size(self, num_policy_steps: int) -> int:
        return self.num_joints + (2 + COMMAND_CHANNELS) * (num_policy_steps - 1)  # + phases, commands

    def split_context(self, flat: torch.Tensor, num_policy_steps: int):
        """(last_action [J], phases [C-1, 2], commands [C-1, 3]) views of a flat device buffer."""
        later = num_policy_steps - 1
        action, phases, commands = torch.split(flat, [self.num_joints, 2 * later, COMMAND_CHANNELS * later])
        return action, phases.view(later, 2), commands.view(later, COMMAND_CHANNELS)

    def begin(self, last_action: torch.Tensor) -> None:
        self.last_action.copy_(last_action.expand_as(self.last_action))

    @torch.no_grad()
    def targets(self, qpos: torch.Tensor, qvel: torch.Tensor, command: torch.Tensor, phase: torch.Tensor):
        """[N, J] the policy's targets for the rollouts' states [N, nq], [N, nv]."""
        N = qpos.shape[0]
        obs = build_observation(qpos, qvel, self.last_action, command.expand(N, 3), phase.expand(N, 2),
                                self.q_default)
        action = torch.cat([self.module(row) for row in obs.split(1)]) if self.row_by_row else self.module(obs)
        self.last_action.copy_(action)
        return action_to_target(action, self.q_default)


def closed_loop_rollout(backend, residual: torch.Tensor, command_offsets: torch.Tensor, first_target: torch.Tensor,
                        prior: RolloutPrior, context: torch.Tensor, num_policy_steps: int, steps_per_chunk: int):
    """Roll out targets = policy target + residual [N, T, J], chunk by chunk: exactly what the world executes
    (q_rl + residual; the knots were clipped to the joint range, the policy's own targets are not). The first
    period's policy target is the world's; at each later policy step the policy gets the context's command plus
    that rollout's offset at that time (command_offsets [N, T, 3])."""
    last_action, phases, commands = prior.split_context(context, num_policy_steps)
    prior.begin(last_action)
    N, T, _ = residual.shape
    base = first_target.expand(N, -1)
    qpos = qvel = None
    bases = []
    for c, start in enumerate(range(0, T, steps_per_chunk)):
        if c > 0:
            base = prior.targets(qpos, qvel, commands[c - 1] + command_offsets[:, start], phases[c - 1])
        stop = min(start + steps_per_chunk, T)
        bases.append(base[:, None].expand(-1, stop - start, -1))
        qpos, qvel = backend.run_chunk(start, base[:, None] + residual[:, start:stop])
    rollout = backend.loaded_rollout()
    rollout.prior_targets = torch.cat(bases, dim=1)
    return rollout


def prior_context(clock, command_at: Callable[[float], np.ndarray], last_action: np.ndarray, t0: float,
                  num_policy_steps: int) -> PriorContext:
    """The context of a plan starting at t0, a policy step: the world's clock advanced as the world will."""
    clock = copy.deepcopy(clock)
    phases, commands = [], []
    for c in range(1, num_policy_steps):
        command = np.asarray(command_at(t0 + c * POLICY_DT), dtype=float)
        phases.append(clock.update(command))
        commands.append(command)
    return PriorContext(np.asarray(last_action, dtype=float).reshape(-1), np.array(phases).reshape(-1, 2),
                        np.array(commands).reshape(-1, 3))
