"""Probe: RL vs RGB survival over the gait phase at which a push from behind lands. Adds a suite 'phases' (both
priors x the straight and slow walks and the lanes -0.5/-0.3 m x forward 40 N s after 3 s at PHASES evenly spaced
gait phases) to scripts/evaluate.py, then runs it with the remaining arguments:

    PHASES=8 python phase_sweep.py --suite phases --seeds 16 --backend warp --engine batched --out /tmp/x
"""
import importlib.util
import os
import sys
from pathlib import Path

from rgb_warp import suite
from rgb_warp.disturbances import Push
from rgb_warp.tasks import lane_change

PHASES = int(os.environ.get("PHASES", "8"))


def phases(seeds: int = 5):
    tasks = [suite._short("straight_walk", 6.0), suite._short("slow_walk", 6.0),
             lane_change(-0.5, duration=6.0), lane_change(-0.3, duration=6.0)]
    pushes = [Push.impulse(3.0, 40.0, "forward", phase=i / PHASES) for i in range(PHASES)]
    return suite._grid(["fastsac", "ppo"], tasks, pushes, range(seeds))


suite.SUITES["phases"] = phases
spec = importlib.util.spec_from_file_location("evaluate", Path(__file__).resolve().parents[3] / "scripts/evaluate.py")
evaluate = importlib.util.module_from_spec(spec)
spec.loader.exec_module(evaluate)
sys.exit(evaluate.main(sys.argv[1:]))
