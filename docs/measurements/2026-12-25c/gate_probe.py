"""Which pushes of the `full` grid open the recovery gate (and so make a batch forecast): pure RL, seed 0, the
straight walk pushed at phase 0 and standing, the gate (defaults) fed the world's base velocity step by step.

    python docs/measurements/2026-12-25c/gate_probe.py
"""
import torch

from rgb_warp.factory import load_setup, make_controller
from rgb_warp.loop import run_task
from rgb_warp.recovery import RecoveryConfig, RecoveryGate
from rgb_warp.suite import full

for prior in ("ppo", "fastsac"):
    setup = load_setup(prior)
    cases = [c for c in full(1) if c.prior == prior and c.task.name in ("straight_walk", "stand") and c.push != "none"
             and ("phase 0.00" in c.push or "phase" not in c.push)]
    for case in cases:
        trajectory = run_task(setup.world, make_controller(setup, case.task, "rl"), case.task, seed=0)
        gate, open_steps = RecoveryGate(RecoveryConfig(), setup.world.opt.timestep), 0
        for t, qpos, velocity in zip(trajectory.time, trajectory.qpos, trajectory.base_lin_vel):
            qvel = torch.zeros(1, setup.world.nv, dtype=torch.float64)
            qvel[0, :3] = torch.as_tensor(velocity)
            open_steps += int(gate.update(float(t), qvel, torch.as_tensor(qpos)[None])[0])
        print(prior, case.task.name, case.push, "gate open steps", open_steps, "fell", trajectory.fell, flush=True)
