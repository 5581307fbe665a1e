"""PPO, standing, 30 N s push to the left at 2 s (the robust grid's cell), 5 seeds: RL vs RGB lateral position.

    python docs/measurements/2026-12-15d/ppo_pushed_stand.py
"""
import numpy as np
import torch

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.factory import load_setup
from rgb_warp.mppi import MPPIConfig
from rgb_warp.suite import robust

torch.set_num_threads(2)
cases = [c for c in robust(5) if c.prior == "ppo" and c.task.name == "stand" and c.push != "none"]
setup = load_setup("ppo", planner=PlannerModelConfig().options())
res = {k: run_batch(setup, [Episode(c.task, c.seed) for c in cases], k, MPPIConfig(), "mujoco") for k in ("rl", "rgb")}
for k, rs in res.items():
    for c, r in zip(cases, rs):
        y = r.trajectory.base_pos[:, 1]
        at = " ".join(f"{y[int(s / 0.002)]:.3f}" for s in (1.9, 2.2, 2.5, 2.8, 3.2, 3.6, 3.99))
        print(k, c.seed, f"rmse {np.sqrt(np.mean(y**2)):.4f}", "y at 1.9 2.2 2.5 2.8 3.2 3.6 4.0 s:", at,
              "gate", r.stats.recovery_steps)
