"""A task cost that keeps the plans near the prior's targets (the prior_distance term, weight W) on a cell RGB
fails: PPO's slow walk (6 s) pushed 40 N s from behind at phase 0.125 after 3 s, seeds 0-7, RGB at the defaults
plus that term, and the same walk unpushed. CPU, batched engine. Usage: python prior_distance_probe.py W [W ...]"""
import sys

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup
from rgb_warp.metrics import episode_metrics
from rgb_warp.suite import _short

setup = load_setup(policy="ppo", planner=PlannerModelConfig().options())
walk = _short("slow_walk", 6.0)
for weight in [float(w) for w in sys.argv[1:]]:
    costs = {**walk.costs, "prior_distance": weight} if weight > 0 else walk.costs
    for label, pushes in (("pushed", (Push.impulse(3.0, 40.0, "forward", phase=0.125),)), ("unpushed", ())):
        task = walk.with_(costs=costs, pushes=pushes)
        results = run_batch(setup, [Episode(task, s) for s in range(8)], kind="rgb")
        metrics = [episode_metrics(r.trajectory, task) for r in results]
        up = [m for m, r in zip(metrics, results) if not r.trajectory.fell]
        lateral = sum(m["lateral_rmse"] for m in up) / max(len(up), 1)
        steps = sum(m["target_step_rms"] for m in metrics) / len(metrics)
        print(f"W {weight} {label}: survived {len(up)}/8, lateral RMSE of those up {lateral:.4f} m, "
              f"target step {steps:.4f}", flush=True)
