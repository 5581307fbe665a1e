"""Probe (not product code): carry each plan's correction over to the prior's next target instead of sampling
around the new target afresh (the batched runner resets the plans' mean to the prior at every policy step).
CARRY=<k>: the new mean is the new prior target plus k x the last plan's correction (0: the defaults);
CARRY_JOINTS=legs / upper: only the legs' / the other joints' correction is carried.
Prints the tracking metrics and target_step_rms per seed.
Usage: [TASK=squat] CARRY=1 python carry_probe.py <policy> <seeds>"""
import dataclasses
import os
import sys

import numpy as np
import torch

from rgb_warp.batched import runner
from rgb_warp.config import PlannerModelConfig
from rgb_warp.factory import load_setup
from rgb_warp.metrics import episode_metrics
from rgb_warp.tasks import get_task

CARRY = float(os.environ.get("CARRY", "0"))
JOINTS = os.environ.get("CARRY_JOINTS", "all")
original_plan = runner._Loop._plan


def carried_plan(self, t, q_rl, generation, command, latest):
    if CARRY and latest is not None and latest.generation != generation:
        # the spline is linear in its knots and reproduces a constant: shifting the knots shifts the mean
        share = torch.full((q_rl.shape[1],), CARRY, dtype=q_rl.dtype, device=q_rl.device)
        if JOINTS != "all":
            legs = self.legs.to(q_rl.device)
            share = share * (legs if JOINTS == "legs" else 1 - legs)
        knots = share * (latest.knots - latest.prior_target[:, None]) + q_rl[:, None]
        latest = dataclasses.replace(latest, knots=knots, generation=generation)
    return original_plan(self, t, q_rl, generation, command, latest)


runner._Loop._plan = carried_plan
policy, seeds = sys.argv[1], [int(s) for s in sys.argv[2].split(",")]
task = get_task(os.environ.get("TASK", "straight_walk"))
setup = load_setup(policy=policy, planner=PlannerModelConfig().options())  # the defaults' planner model
runner._Loop.legs = torch.tensor([("hip" in n or "knee" in n or "ankle" in n) for n in setup.info.joint_names],
                                 dtype=torch.float32)
results = runner.run_batch(setup, [runner.Episode(task, s) for s in seeds], kind="rgb")
lateral, steps = [], []
label = f"CARRY={CARRY:g}" + ("" if JOINTS == "all" else f" {JOINTS}")
for seed, r in zip(seeds, results):
    m = episode_metrics(r.trajectory, task)
    lateral.append(m["lateral_rmse"])
    steps.append(m["target_step_rms"])
    print(f"{policy} {task.name} {label} seed {seed}: lateral {m['lateral_rmse']:.4f} heading "
          f"{m['heading_rmse_deg']:.3f} deg vx RMSE {m['vx_rmse']:.3f} mean vx {m['mean_vx']:.3f} height RMSE "
          f"{m.get('height_rmse', float('nan')):.4f} target_step_rms {m['target_step_rms']:.4f} fell {m['fell']}")
print(f"{policy} {task.name} {label}: lateral {np.mean(lateral):.4f} ± {np.std(lateral):.4f}, target_step_rms "
      f"{np.mean(steps):.4f}")
