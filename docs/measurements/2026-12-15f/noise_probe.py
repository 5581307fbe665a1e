"""Probe: mirrored (antithetic) knot noise vs independent noise (CPU, batched sync, 3 seeds; noise_probe.log).

    python noise_probe.py mirrored|independent fastsac|ppo straight_walk|squat 0,1,2

The logged runs patched GaussianKnotSampler.__call__ with the same draws before MPPIConfig.noise existed.
"""
import sys
import time

import numpy as np
import torch

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.factory import load_setup
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.tasks import get_task

torch.set_num_threads(2)
mode, prior, task_name = sys.argv[1], sys.argv[2], sys.argv[3]
seeds = [int(s) for s in sys.argv[4].split(",")]
setup = load_setup(prior, planner=PlannerModelConfig().options())
task = get_task(task_name)
start = time.time()
results = run_batch(setup, [Episode(task, s) for s in seeds], "rgb", MPPIConfig(noise=mode), "mujoco")
rows = [episode_metrics(r.trajectory, task) for r in results]
for key in ("lateral_rmse", "heading_rmse_deg", "vx_rmse", "mean_vx", "height_rmse"):
    vals = [r.get(key, np.nan) for r in rows]
    print(mode, prior, task_name, key, np.round(vals, 4), f"mean {np.mean(vals):.4f}")
print("fell", [r["fell"] for r in rows])
print(f"wall {time.time() - start:.0f} s")
