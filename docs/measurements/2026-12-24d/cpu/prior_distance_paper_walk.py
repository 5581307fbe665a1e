"""The prior_distance term (weight W) added to the paper's straight walk (FastSAC, 11.265 s, 1 m/s), seeds 0-2 in one
batch: lateral and heading RMSE, vx RMSE, what the bound of 0.025 m is checked on. CPU, batched engine, sync.
Usage: python prior_distance_paper_walk.py W [W ...]"""
import sys

import numpy as np

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.factory import load_setup
from rgb_warp.metrics import episode_metrics
from rgb_warp.tasks import get_task

setup = load_setup(policy=sys.argv[1], planner=PlannerModelConfig().options())
walk = get_task("straight_walk")
for weight in [float(w) for w in sys.argv[2:]]:
    task = walk.with_(costs={**walk.costs, "prior_distance": weight}) if weight > 0 else walk
    results = run_batch(setup, [Episode(task, s) for s in range(3)], kind="rgb")
    metrics = [episode_metrics(r.trajectory, task) for r in results]
    row = {k: np.mean([m[k] for m in metrics]) for k in ("lateral_rmse", "heading_rmse_deg", "vx_rmse",
                                                          "target_step_rms")}
    print(f"{sys.argv[1]} W {weight}: fell {[r.trajectory.fell for r in results]}, "
          + ", ".join(f"{k} {v:.4f}" for k, v in row.items()), flush=True)
