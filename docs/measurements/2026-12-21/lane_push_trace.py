"""A lane change pushed toward its lane (the `full` grid's FastSAC lane -0.1 m, right 20 N s at phase 0.5 after
3 s; RGB 0.236 vs RL 0.163 m on the H200): the pelvis' lateral offset from the lane, yaw and world velocity of RL
and RGB every 0.25 s (CPU, batched engine, one seed each).
Usage: python lane_push_trace.py [seed] [policy] [offset] [direction] [impulse] [phase]
VARIANT=noguide (no lateral command guidance) | nogate (no recovery gate) | noline (no line guidance) | nowarm (no
warm start) | ess05 (ESS target 0.5) | x (the defaults): RGB only."""
import os
import sys

import numpy as np

from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.disturbances import Push
from rgb_warp.factory import load_setup
from rgb_warp.geometry import yaw_of
from rgb_warp.guidance import GuidanceConfig
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.recovery import RecoveryConfig
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.tasks import lane_change

seed, policy, offset, direction, impulse, phase = (sys.argv[1:7] + ["0", "fastsac", "-0.1", "right", "20", "0.5"][
    len(sys.argv[1:7]):])
setup = load_setup(policy=policy, planner=PlannerModelConfig().options())
task = lane_change(float(offset)).with_(pushes=(Push.impulse(3.0, float(impulse), direction, phase=float(phase)),))
variant = os.environ.get("VARIANT", "")
robustness = {"noguide": RobustnessConfig(guidance=GuidanceConfig(gain=0.0)),
              "nogate": RobustnessConfig(recovery=RecoveryConfig(speed=0.0))}.get(variant)
if variant == "noline":
    task = task.with_param("heading", "lookahead", None)
kinds = ("rgb",) if variant else ("rl", "rgb")
planner = MPPIConfig(ess_target=0.5) if variant == "ess05" else None
out = {kind: run_batch(setup, [Episode(task, int(seed))], kind=kind, robustness=robustness, planner=planner,
                       warm_start=variant != "nowarm")[0].trajectory for kind in kinds}
y_des = task.param("lateral_position", "y_des", None)
for kind, tr in out.items():
    print(kind, "lateral RMSE", round(episode_metrics(tr, task)["lateral_rmse"], 4), "fell", tr.fell)
for i in range(int(2.5 / 0.002), len(out["rgb"].time), int(os.environ.get("EVERY", 125))):
    row = [f"t {out['rgb'].time[i]:.2f} lane {y_des(out['rgb'].time[i]):+.2f}"]
    for kind, tr in out.items():
        e = tr.base_pos[i, 1] - y_des(tr.time[i])
        row.append(f"{kind} e {e:+.3f} yaw {np.degrees(yaw_of(tr.base_quat[i])):+6.1f} "
                   f"v {tr.base_lin_vel[i, 0]:+.2f},{tr.base_lin_vel[i, 1]:+.2f}")
    print(" | ".join(row))
