"""Probe of command guidance on one suite cell (guidance_probes.log): RL, RGB and, patched onto the prior's command,
vy guidance toward the line and/or wz guidance toward a line-of-sight heading ('rgbg': RGB guided, 'rlg': RL).

    python guidance_probe.py '{"kvy": 1.5, "dvy": 0.05, "vmax": 0.5}' "ppo:straight_walk:left 30" 0,1,2 rl,rgbg

Written before rgb_warp.guidance existed; with today's code 'rgb' already has the built-in guidance.
"""
import json
import math
import sys
import time

import numpy as np
import torch

from rgb_warp.config import LoopConfig, PlannerModelConfig
from rgb_warp.factory import load_setup, make_controller
from rgb_warp.loop import run_task
from rgb_warp.mppi import MPPIConfig
from rgb_warp.suite import pushes, robust
from rgb_warp.tasks import reference_at

torch.set_num_threads(2)
P = json.loads(sys.argv[1])  # kvy, dvy, vmax, kwz, dwz, amax, L, wmax, cost_amax
prior_name, task_name, push = sys.argv[2].split(":")
seeds = [int(s) for s in sys.argv[3].split(",")]
kinds = sys.argv[4].split(",")
suite = pushes(5) if "40" in push or "60" in push else robust(5)
cases = [c for c in suite if (c.prior, c.task.name) == (prior_name, task_name) and c.push.startswith(push)
         and c.seed in seeds]
setup = load_setup(prior_name, planner=PlannerModelConfig().options())


def yaw_of(q):
    return math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] * q[2] + q[3] * q[3]))


def offset(task, t, qpos):
    e = qpos[1] - float(reference_at(task.param("lateral_position", "y_des"), np.array([t]), 0.0)[0])
    yaw, off = yaw_of(qpos[3:7]), np.zeros(3)
    beyond = math.copysign(max(abs(e) - P.get("dvy", 0.1), 0.0), e)
    if P.get("kvy", 0) > 0:
        v = float(np.clip(-P["kvy"] * beyond, -P["vmax"], P["vmax"]))
        off[:2] = [math.sin(yaw) * v, math.cos(yaw) * v]
    beyond = math.copysign(max(abs(e) - P.get("dwz", 0.1), 0.0), e)
    if P.get("kwz", 0) > 0 and beyond != 0:
        ref = -float(np.clip(math.atan(beyond / P.get("L", 0.5)), -P["amax"], P["amax"]))
        err = (ref - yaw + math.pi) % (2 * math.pi) - math.pi
        off[2] = float(np.clip(P["kwz"] * err, -P.get("wmax", 1.0), P.get("wmax", 1.0)))
    return off


def guide(prior, task):
    act = prior.act

    def guided(data):
        if prior.step_count % prior.decimation:
            return act(data)
        schedule = prior.command
        prior.command = type(schedule).constant(tuple(schedule(data.time) + offset(task, data.time, data.qpos)))
        try:
            return act(data)
        finally:
            prior.command = schedule

    prior.act = guided


for kind in kinds:
    values = []
    for c in cases:
        task = c.task
        if kind.startswith("rgb") and "cost_amax" in P and task.param("heading", "lookahead"):
            task = task.with_param("heading", "max_angle", P["cost_amax"])
        controller = make_controller(setup, task, "rl" if kind.startswith("rl") else "rgb", MPPIConfig(seed=c.seed),
                                     "mujoco", LoopConfig(mode="sync"))
        if kind in ("rgbg", "rlg"):
            guide(controller if kind == "rlg" else controller.prior, task)
        start = time.time()
        traj = run_task(setup.world, controller, task, seed=c.seed)
        y = traj.base_pos[:, 1]
        yaw = np.degrees([yaw_of(q) for q in traj.base_quat])
        rmse = float(np.sqrt(np.mean(y ** 2)))
        values.append(np.nan if traj.fell else rmse)
        at = [min(int(s / 0.002), len(y) - 1) for s in (1.9, 2.5, 3.0, 3.5, 4.0, 5.0, 5.99)]
        print(kind, c.seed, "FELL" if traj.fell else "", f"rmse {rmse:.4f} y:", " ".join(f"{y[i]:+.2f}" for i in at),
              "| yaw", " ".join(f"{yaw[i]:+.0f}" for i in at), f"| x {traj.base_pos[-1, 0]:.2f}",
              f"({time.time() - start:.0f} s)", flush=True)
    print("==", kind, sys.argv[2], "mean", round(float(np.nanmean(values)), 4), "falls", int(np.isnan(values).sum()))
