"""The recovery gate's signal, |v_xy - running average| (time constant 0.5 s), on undisturbed episodes (both
priors, RL and RGB at the defaults, 3 seeds) and after pushes (FastSAC walk, seed 0): its maximum per case."""
from dataclasses import replace

import numpy as np

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup, planner_options
from rgb_warp.mppi import MPPIConfig
from rgb_warp.recovery import RecoveryConfig
from rgb_warp.tasks import get_task, lane_change


def signal(traj, dt=0.002, tau=0.5):
    v = traj.base_lin_vel[:, :2]
    average, out = v[0].copy(), []
    for x in v:
        out.append(np.linalg.norm(x - average))
        average = average + dt / tau * (x - average)
    return np.array(out)


tasks = [replace(get_task("straight_walk"), duration=4.0), replace(get_task("slow_walk"), duration=4.0),
         replace(get_task("stand"), duration=3.0), lane_change(0.3, at=0.5, duration=3.0),
         replace(get_task("squat"), duration=4.0)]
for prior in ("fastsac", "ppo"):
    setup = load_setup(prior, planner=planner_options("fast"))
    for task in tasks:
        for kind in ("rl", "rgb"):
            runs = run_batch(setup, [Episode(task, s) for s in range(3)], kind, MPPIConfig(),
                             recovery=RecoveryConfig(speed=0.0))
            print(f"{prior} {task.name} {kind}: max signal {max(signal(r.trajectory).max() for r in runs):.2f} m/s",
                  flush=True)
setup = load_setup("fastsac", planner=planner_options("fast"))
walk = replace(get_task("straight_walk"), duration=3.0)
for impulse in (10.0, 20.0, 30.0, 60.0):
    for direction in ("left", "right", "backward"):
        run = run_batch(setup, [Episode(walk.with_(pushes=(Push.impulse(2.0, impulse, direction),)), 0)], "rl")[0]
        print(f"fastsac walk, RL, {impulse:.0f} N s {direction} at 2 s: max signal "
              f"{signal(run.trajectory).max():.2f} m/s", flush=True)
