"""The paper's straight walk (11.265 s, FastSAC, seeds 0 1 2, CPU sync, batched engine) with sat_probe's
saturating costs: the metrics the issue asks to keep.

    python paper_probe.py sat=0.1,0.1 [prior]
"""
import sys

import numpy as np
import sat_probe
import torch

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.factory import load_setup
from rgb_warp.metrics import episode_metrics
from rgb_warp.tasks import get_task

torch.set_num_threads(2)


def main() -> None:
    variant, prior = sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else "fastsac")
    if variant.startswith("sat="):
        lateral, heading = (float(v) for v in variant[4:].split(","))
        sat_probe.costs.COST_TERMS["lateral_position"] = sat_probe.saturated("lateral_position", lateral)
        sat_probe.costs.COST_TERMS["heading"] = sat_probe.saturated("heading", heading)
    kind, rob, planner = sat_probe.probe.settings("rl" if variant == "rl" else "default")
    task = get_task("straight_walk")
    setup = load_setup(prior, planner=PlannerModelConfig().options())
    results = run_batch(setup, [Episode(task, s) for s in (0, 1, 2)], kind, planner, "mujoco", robustness=rob)
    values = [episode_metrics(r.trajectory, task) for r in results]
    for key in ("lateral_rmse", "heading_rmse_deg", "vx_rmse", "fell"):
        v = [float(x[key]) for x in values]
        print(f"{prior} straight_walk {variant} {key}: {np.round(v, 4)} mean {np.mean(v):.4f}")


if __name__ == "__main__":
    main()
