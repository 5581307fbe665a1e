"""The guided command of RGB on PPO's pushed walk (robust grid, seed 0): t, y, commanded vy, pushed flag."""
import sys
from dataclasses import replace

from rgb_warp import guidance, suite
from rgb_warp.factory import make_controller
from rgb_warp.guidance import GuidanceConfig
from rgb_warp.loop import run_task
from rgb_warp.mppi import MPPIConfig
from rgb_warp.robustness import RobustnessConfig

log = []
orig = guidance.EpisodeGuidance.command
def command(self, t, cmd, qpos, pushed=False):
    out = orig(self, t, cmd, qpos, pushed)
    log.append((t, qpos[1], out[0], out[1], pushed))
    return out
guidance.EpisodeGuidance.command = command
cap = None if sys.argv[1] == "none" else float(sys.argv[1])
rob = RobustnessConfig(guidance=GuidanceConfig(gain=3.0, max_speed=1.0, pushed_max_speed=cap))
case = [c for c in suite.robust(5) if c.prior == "ppo" and c.task.name == "straight_walk" and c.push != "none"][0]
setup = suite._setup(case.prior)
ctl = make_controller(setup, case.task, "rgb", replace(MPPIConfig(), seed=case.seed), "mujoco", suite.SYNC, rob)
traj = run_task(setup.world, ctl, case.task, seed=case.seed)
for t, y, vx, vy, p in log[::5]:
    print(f"{t:5.2f} y {y:+.3f} cmd ({vx:+.2f}, {vy:+.2f}) pushed {p}")
