"""Probe one suite cell with RL or RGB variants: lateral RMSE per seed and y(t).

    python cell_probe.py ppo straight_walk left default        # prior, task, push label prefix, variant
    python cell_probe.py ppo straight_walk left hold=1.0+gain=3   # variants joined by '+'
    SUITE=full python cell_probe.py fastsac straight_walk "forward 40 N s @ phase 0.50" default   # robust: default

Variants: rl (pure RL), default, nogate (recovery gate off), hold=<s>, axis=all|lateral|no-forward (the
gate's), gain=<1/s>, vmax=<m/s>, db=<m>, noguide (guidance off), N=<samples>,
wz=k,deadband,lookahead,max_angle,max_rate (the prior also commanded a yaw rate k x (line-of-sight heading - yaw)
beyond the deadband, patched onto the guidance).
"""
import os
import sys
import time
from dataclasses import replace

import numpy as np
import torch

from rgb_warp import guidance
from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.config import PlannerModelConfig
from rgb_warp.factory import load_setup
from rgb_warp.guidance import GuidanceConfig
from rgb_warp.metrics import episode_metrics
from rgb_warp.mppi import MPPIConfig
from rgb_warp.recovery import RecoveryConfig
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.suite import full, pushes, robust

torch.set_num_threads(2)
YAW_GUIDANCE = {}
plain_offsets = guidance.command_offsets


def offsets_with_yaw_rate(config, qpos, line):
    offset = plain_offsets(config, qpos, line)
    if not YAW_GUIDANCE:
        return offset
    g = YAW_GUIDANCE
    beyond = guidance.beyond_deadband(qpos[:, 1] - line, g["deadband"])
    yaw_ref = -torch.atan(beyond / g["lookahead"]).clamp(-g["max_angle"], g["max_angle"])
    w, x, y, z = qpos[:, 3], qpos[:, 4], qpos[:, 5], qpos[:, 6]
    yaw = torch.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    error = torch.remainder(yaw_ref - yaw + torch.pi, 2 * torch.pi) - torch.pi
    wz = torch.where(beyond != 0, (g["k"] * error).clamp(-g["max_rate"], g["max_rate"]), torch.zeros_like(error))
    return offset + torch.stack([torch.zeros_like(wz), torch.zeros_like(wz), wz], dim=-1)


def settings(variant: str):
    kind, rob, planner = "rgb", RobustnessConfig(), MPPIConfig()
    guide = lambda **kw: replace(rob, guidance=replace(rob.guidance, **kw))
    for item in variant.split("+"):
        key, _, value = item.partition("=")
        if key == "rl":
            kind = "rl"
        elif key == "nogate":
            rob = replace(rob, recovery=RecoveryConfig(speed=0.0))
        elif key == "hold":
            rob = replace(rob, recovery=replace(rob.recovery, hold=float(value)))
        elif key == "axis":
            rob = replace(rob, recovery=replace(rob.recovery, axis=value))
        elif key in ("gain", "vmax", "db"):
            rob = guide(**{{"gain": "gain", "vmax": "max_speed", "db": "deadband"}[key]: float(value)})
        elif key == "noguide":
            rob = replace(rob, guidance=GuidanceConfig(gain=0.0))
        elif key == "N":
            planner = replace(planner, num_samples=int(value))
        elif key == "wz":
            names = ("k", "deadband", "lookahead", "max_angle", "max_rate")
            YAW_GUIDANCE.update(zip(names, (float(v) for v in value.split(","))))
        elif key != "default":
            raise SystemExit(f"unknown variant {key!r}")
    return kind, rob, planner


def main() -> None:
    prior, task_name, push, variant = sys.argv[1:5]
    seeds = [int(s) for s in sys.argv[5].split(",")] if len(sys.argv) > 5 else [0, 1, 2, 3, 4]
    suite = {"robust": robust, "pushes": pushes, "full": full}[os.environ.get("SUITE", "robust")](5)
    cases = [c for c in suite if (c.prior, c.task.name) == (prior, task_name) and c.push.startswith(push)
             and c.seed in seeds]
    kind, rob, planner = settings(variant)
    guidance.command_offsets = offsets_with_yaw_rate
    setup = load_setup(prior, planner=PlannerModelConfig().options())
    start = time.time()
    results = run_batch(setup, [Episode(c.task, c.seed) for c in cases], kind, planner, "mujoco", robustness=rob)
    values = [episode_metrics(r.trajectory, c.task) for r, c in zip(results, cases)]
    lateral = [v["lateral_rmse"] for v in values]
    print(f"{prior} {task_name} {push} {variant}: lateral {np.round(lateral, 3)} mean {np.mean(lateral):.4f} "
          f"fell {sum(v['fell'] for v in values)} ({time.time() - start:.0f}s)")
    if task_name.startswith("turn"):  # a turn's tracking metric (added 2026-12-15i)
        print(f"   heading RMSE [deg] {np.round([v['heading_rmse_deg'] for v in values], 2)} "
              f"mean of survivors {np.mean([v['heading_rmse_deg'] for v in values if not v['fell']]):.2f}")
    times = np.array([1.9, 2.5, 3.0, 3.5, 4.0, 5.0, 5.9])
    for r in results:
        trajectory = r.trajectory
        rows = [int(np.argmin(np.abs(trajectory.time - t))) for t in times]
        y = trajectory.base_pos[:, 1] - trajectory.base_pos[0, 1]
        print("   y@", np.round(y[rows], 2), "fell at", trajectory.fall_time, "recovery steps",
              r.stats.recovery_steps)


if __name__ == "__main__":
    main()
