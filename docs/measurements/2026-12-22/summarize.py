"""Mean ± std over the seeds of each run's tracking and planner figures: python summarize.py DIR [DIR ...]
(each DIR holding a results.json of scripts/run_warp.py)."""
import json
import sys

import numpy as np

KEYS = ("lateral_rmse", "heading_rmse_deg", "vx_rmse", "height_rmse", "update_rate_hz_mean", "staleness_ms_mean",
        "plan_delay_ms_mean", "predicted_ms_mean")

for path in sys.argv[1:]:
    runs = json.load(open(f"{path}/results.json"))["runs"]
    groups: dict = {}
    for run in runs:
        groups.setdefault((run.get("experiment"), run.get("controller")), []).append(run)
    for (experiment, controller), group in groups.items():
        figures = []
        for key in KEYS:
            values = [r[key] for r in group if r.get(key) is not None]
            if values:
                figures.append(f"{key} {np.mean(values):.4f} ± {np.std(values):.4f}")
        print(path.rstrip("/").split("/")[-1], experiment, controller, len(group), " | ".join(figures))
