"""How fast the gait itself turns the pelvis: the world yaw rate of pure RL on the unpushed walks and the stand
(both priors, 3 seeds, CPU): its RMS and largest |w_z - wz| after the first second."""
import numpy as np

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.factory import load_setup
from rgb_warp.tasks import get_task

for policy in ("fastsac", "ppo"):
    setup = load_setup(policy=policy, planner=PlannerModelConfig().options())
    for name in ("straight_walk", "slow_walk", "stand", "lane_change"):
        task = get_task(name)
        results = run_batch(setup, [Episode(task, s) for s in (0, 1, 2)], kind="rl")
        rates = []
        for r in results:
            tr = r.trajectory
            dq = np.gradient(tr.qpos[:, 3:7], tr.time, axis=0)  # the world angular velocity is 2 dq q*
            w, x, y, z = tr.qpos[:, 3], tr.qpos[:, 4], tr.qpos[:, 5], tr.qpos[:, 6]
            dw, dx, dy, dz = dq.T
            wz_world = 2 * (w * dz - z * dw + x * dy - y * dx)
            keep = tr.time >= 1.0
            rates.append(wz_world[keep] - np.array([task.command(t)[2] for t in tr.time[keep]]))
        rates = np.concatenate(rates)
        print(f"{policy:8s} {name:14s} yaw rate RMS {np.sqrt(np.mean(rates ** 2)):.3f} rad/s, "
              f"max |.| {np.abs(rates).max():.3f} rad/s, 99.9th pct {np.percentile(np.abs(rates), 99.9):.3f}")
