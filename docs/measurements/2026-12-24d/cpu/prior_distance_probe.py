"""A task cost that keeps the plans near the prior's targets (the prior_distance term, weight W) on a cell RGB
fails: a slow walk (6 s) pushed 40 N s from behind at a gait phase after 3 s (default PPO at phase 0.125), seeds
0-7, RGB at the defaults plus that term, and the same walk unpushed. CPU, batched engine.
Usage: python prior_distance_probe.py W [W ...] [--prior fastsac --phase 0.5] [--walk-leg-sigma none]"""
import argparse
from dataclasses import replace

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.suite import _short

parser = argparse.ArgumentParser()
parser.add_argument("weights", type=float, nargs="+")
parser.add_argument("--prior", default="ppo")
parser.add_argument("--phase", type=float, default=0.125)
parser.add_argument("--walk-leg-sigma", default="0.1", help="'none': the legs' sigma 0.2 while walking")
args = parser.parse_args()
planner = replace(MPPIConfig(), walk_leg_sigma=None if args.walk_leg_sigma == "none" else float(args.walk_leg_sigma))
setup = load_setup(policy=args.prior, planner=PlannerModelConfig().options())
walk = _short("slow_walk", 6.0)
for weight in args.weights:
    costs = {**walk.costs, "prior_distance": weight} if weight > 0 else walk.costs
    for label, pushes in (("pushed", (Push.impulse(3.0, 40.0, "forward", phase=args.phase),)), ("unpushed", ())):
        task = walk.with_(costs=costs, pushes=pushes)
        results = run_batch(setup, [Episode(task, s) for s in range(8)], kind="rgb", planner=planner)
        metrics = [episode_metrics(r.trajectory, task) for r in results]
        up = [m for m, r in zip(metrics, results) if not r.trajectory.fell]
        lateral = sum(m["lateral_rmse"] for m in up) / max(len(up), 1)
        steps = sum(m["target_step_rms"] for m in metrics) / len(metrics)
        print(f"{args.prior} phase {args.phase} legs {args.walk_leg_sigma} W {weight} {label}: survived {len(up)}/8, "
              f"lateral RMSE of those up {lateral:.4f} m, target step {steps:.4f}", flush=True)
