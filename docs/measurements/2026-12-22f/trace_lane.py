"""Trace PPO's lanes pushed forward 40 N s at a gait phase (the `full` grid at eight phases), RL and RGB, seeds
0-4, every 0.1 s from 2.5 s: the offset from the lane (y - y_des), the world lateral and forward velocity, the
yaw and the pelvis height, each the mean over the seeds that survive to that time; and who falls when.

    python trace_lane.py lane_change_+0.30 lane_change_-0.30 [phase 0.25] [--flags as evaluate.py's]
"""
import sys

import numpy as np
import torch

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.factory import load_setup
from rgb_warp.mppi import MPPIConfig
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.suite import full
from rgb_warp.tasks import reference_at

torch.set_num_threads(2)
TIMES = np.round(np.arange(2.5, 5.01, 0.1), 2)


def main() -> None:
    tasks = [a for a in sys.argv[1:] if a.startswith("lane")]
    phase = next((a for a in sys.argv[1:] if a[0].isdigit()), "0.25")
    cases = [c for c in full(5, 8) if c.prior == "ppo" and c.task.name in tasks
             and c.push == f"forward 40 N s @ phase {phase} after 3 s"]
    setup = load_setup("ppo", planner=PlannerModelConfig().options())
    for kind in ("rl", "rgb"):
        results = run_batch(setup, [Episode(c.task, c.seed) for c in cases], kind, MPPIConfig(), "mujoco",
                            robustness=RobustnessConfig())
        for name in tasks:
            rows = [(c, r.trajectory) for c, r in zip(cases, results) if c.task.name == name]
            print(f"{kind} {name} @ phase {phase}: fell at", [tr.fall_time for _, tr in rows])
            series = {k: [] for k in ("y-y_des", "vy", "vx", "yaw", "z")}
            for c, tr in rows:
                i = [int(np.argmin(np.abs(tr.time - t))) for t in TIMES]
                y_des = reference_at(c.task.param("lateral_position", "y_des"), tr.time[i], 0.0)
                w, x, y, z = tr.base_quat[i].T
                alive = np.array([tr.fall_time is None or t < tr.fall_time for t in TIMES])
                values = {"y-y_des": tr.base_pos[i, 1] - tr.base_pos[0, 1] - y_des, "vy": tr.base_lin_vel[i, 1],
                          "vx": tr.base_lin_vel[i, 0], "yaw": np.degrees(np.arctan2(2 * (w * z + x * y),
                                                                                1 - 2 * (y * y + z * z))),
                          "z": tr.base_pos[i, 2]}
                for k, v in values.items():
                    series[k].append(np.where(alive, v, np.nan))
            for k, v in series.items():
                print(f"  {k:8s}", " ".join(f"{m:+6.2f}" for m in np.nanmean(np.array(v), axis=0)))
        print("  t       ", " ".join(f"{t:6.2f}" for t in TIMES))


if __name__ == "__main__":
    main()
