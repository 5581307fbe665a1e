"""RGB alone on one cell of a suite (5 seeds, CPU, batched), with cost-parameter overrides: the line-guidance probes.

    python line_guidance_cells.py robust fastsac lane_change_+0.30 push heading.deadband=0.2
    python line_guidance_cells.py pushes ppo straight_walk "right 60" heading.lookahead=none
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
from rgb_warp.suite import SUITES

torch.set_num_threads(2)
suite, prior, task, push = sys.argv[1:5]  # push: "none", "push" (any push) or a part of the push's label
cases = [c for c in SUITES[suite](5) if c.prior == prior and c.task.name == task
         and (c.push == "none" if push == "none" else c.push != "none" and (push == "push" or push in c.push))]


def tweak(t):
    for override in sys.argv[5:]:
        key, value = override.split("=")
        term, name = key.split(".")
        t = t.with_param(term, name, None if value == "none" else float(value))
    return t


setup = load_setup(prior, planner=PlannerModelConfig().options())
start = time.time()
results = run_batch(setup, [Episode(tweak(c.task), c.seed) for c in cases], "rgb", MPPIConfig(), "mujoco")
lateral = [episode_metrics(r.trajectory, c.task)["lateral_rmse"] for c, r in zip(cases, results)]
falls = [round(r.trajectory.fall_time, 2) if r.trajectory.fell else None for r in results]
print(sys.argv[1:], "lateral", " ".join(f"{x:.3f}" for x in lateral), f"mean {np.mean(lateral):.4f}", "falls", falls,
      f"{time.time() - start:.0f} s", flush=True)
