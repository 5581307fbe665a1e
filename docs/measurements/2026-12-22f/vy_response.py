"""How far the priors walk sideways when commanded to: pure RL, command (1.0, vy, 0), 4 s, seed 0, the world's
lateral velocity averaged over 1-4 s:  python vy_response.py"""
import torch

from rgb_warp.config import PlannerModelConfig
from rgb_warp.factory import load_setup, make_controller
from rgb_warp.loop import run_task
from rgb_warp.tasks import Task

torch.set_num_threads(1)
for prior in ("ppo", "fastsac"):
    setup = load_setup(prior, planner=PlannerModelConfig().options())
    for vy in (0.0, 0.2, 0.4):
        task = Task("probe", 4.0, (1.0, vy, 0.0))
        tr = run_task(setup.world, make_controller(setup, task, "rl"), task, seed=0)
        i = (tr.time > 1.0) & (tr.time < 4.0)
        print(prior, "command vy", vy, f"mean world vy 1-4 s {tr.base_lin_vel[i, 1].mean():.3f}",
              f"mean vx {tr.base_lin_vel[i, 0].mean():.3f}", "fell", tr.fell)
