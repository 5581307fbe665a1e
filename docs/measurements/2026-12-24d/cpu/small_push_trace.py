"""PPO's 6 s straight walk pushed left 10 N s after 3 s at phase 0 (the full grid's cell where RGB tracks worse than
RL, 0.1665 vs 0.1512 m on an H100) and at phase 0.5 (where it tracks better): RL and RGB at the defaults, seeds
0-4 in one batch each, the mean over the seeds every 0.25 s of the pelvis' lateral position and yaw, and each
run's lateral RMSE. CPU, batched engine. Usage: python small_push_trace.py [IMPULSE] [PHASE ...]"""
import sys

import numpy as np

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup
from rgb_warp.geometry import yaw_of
from rgb_warp.suite import _short

impulse = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
phases = [float(p) for p in sys.argv[2:]] or [0.0, 0.5]
setup = load_setup(policy="ppo", planner=PlannerModelConfig().options())
for phase in phases:
    task = _short("straight_walk", 6.0).with_(pushes=(Push.impulse(3.0, impulse, "left", phase=phase),))
    runs = {k: [r.trajectory for r in run_batch(setup, [Episode(task, s) for s in range(5)], kind=k)]
            for k in ("rl", "rgb")}
    print(f"== left {impulse} N s at phase {phase}")
    for k, trs in runs.items():
        rmse = [float(np.sqrt(np.mean(tr.base_pos[:, 1] ** 2))) for tr in trs]
        print(f"{k}: lateral RMSE per seed {np.round(rmse, 3).tolist()}, mean {np.mean(rmse):.4f}; fell "
              f"{[tr.fell for tr in trs]}")
    n = min(len(tr.time) for trs in runs.values() for tr in trs)
    for i in range(0, n, 125):
        row = [f"t {i * 0.002:.2f}"]
        for k, trs in runs.items():
            y = np.mean([tr.base_pos[i, 1] for tr in trs])
            yaw = np.degrees(np.mean([yaw_of(tr.base_quat[i]) for tr in trs]))
            row.append(f"{k} y {y:+.3f} yaw {yaw:+5.1f}")
        print(" | ".join(row))
