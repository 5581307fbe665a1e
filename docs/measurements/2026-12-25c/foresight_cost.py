"""What the foresight costs on the CPU: one PPO straight walk pushed 40 N s from behind at phase 0.75 (seed 0),
episodes engine, sync mode, with foresight off, every policy step (the default) and every 5th, one after another
in one process (wall times side by side).

    python docs/measurements/2026-12-25c/foresight_cost.py
"""
import time

from rgb_warp.config import LoopConfig
from rgb_warp.factory import load_setup, make_controller
from rgb_warp.loop import run_task
from rgb_warp.recovery import RecoveryConfig
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.suite import full

case = next(c for c in full(1, phases=8) if c.cell == ("ppo", "straight_walk", "forward 40 N s @ phase 0.75 after 3 s"))
setup = load_setup("ppo")
for label, recovery in (("off", RecoveryConfig(foresight=0.0)), ("every step", RecoveryConfig()),
                        ("every 5th", RecoveryConfig(foresight_every=5))):
    controller = make_controller(setup, case.task, "rgb", backend="mujoco", loop=LoopConfig(mode="sync"),
                                 robustness=RobustnessConfig(recovery=recovery))
    start = time.perf_counter()
    trajectory = run_task(setup.world, controller, case.task, seed=case.seed)
    wall = time.perf_counter() - start
    print(f"foresight {label}: {wall:.1f} s wall for {case.task.duration:g} s, fell {trajectory.fell}, "
          f"shielded steps {controller.stats.shielded_steps}", flush=True)
    controller.close()
