"""Which forecasts fell, and what the foresight decided, at each policy step it forecast, in one RGB episode of a
suite's case (CPU, plain MuJoCo, sync mode, the defaults):

    python docs/measurements/2026-12-25e/cpu/foresight_decisions.py full ppo lane_change_+0.50 \
        "forward 40 N s @ phase 0.00" 0
"""
import sys
from dataclasses import replace

from rgb_warp import suite
from rgb_warp.controllers import rgb
from rgb_warp.factory import make_controller
from rgb_warp.loop import run_task
from rgb_warp.mppi import MPPIConfig
from rgb_warp.robustness import RobustnessConfig

grid, prior, task, push, seed = *sys.argv[1:5], int(sys.argv[5])
case = next(c for c in suite.SUITES[grid]() if c.prior == prior and c.task.name == task and c.push.startswith(push)
            and c.seed == seed)
setup = suite._setup(prior)
controller = make_controller(setup, case.task, "rgb", replace(MPPIConfig(), seed=seed), "mujoco", suite.SYNC,
                             RobustnessConfig())
decisions, decide = [], rgb.decide


def logged(plan_falls, prior_falls, recovering):
    shielded, whole = decide(plan_falls, prior_falls, recovering)
    decisions.append((controller._clock_time, bool(plan_falls[0]), bool(prior_falls[0]), bool(recovering[0]),
                      bool(shielded[0]), bool(whole[0])))
    return shielded, whole


rgb.decide = logged
foreseen = controller.foreseen


def timed_foreseen(data, *args):
    controller._clock_time = float(data.time)
    return foreseen(data, *args)


controller.foreseen = timed_foreseen
traj = run_task(setup.world, controller, case.task, seed=seed)
print(case.prior, case.task.name, case.push, "seed", seed, "rgb; fell", traj.fell, "at", traj.fall_time)
print("forecasts:", len(decisions), "| t, plan's forecast fell, prior's fell, recovering, shielded, whole correction")
for row in decisions:
    if any(row[1:]):
        print(f"  {row[0]:.2f} s: " + " ".join(str(int(x)) for x in row[1:]))
print("first and last forecast at", f"{decisions[0][0]:.2f} s and {decisions[-1][0]:.2f} s" if decisions else "-")
