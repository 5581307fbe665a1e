"""Probe (not product code): scripts/evaluate.py (--workers 1 --engine batched) where, while the recovery gate hands
the world to the prior, the hip-yaw and waist-yaw joints keep the planner's whole correction (its heading cost can
then stop the turn a lateral push starts); the other joints get the gate's blend as usual.
Usage: YAW_JOINTS=2,8,12 python gate_yaw_eval.py <evaluate.py options>"""
import os
import runpy
import sys
from pathlib import Path

from rgb_warp.batched import runner

YAW = [int(i) for i in os.environ.get("YAW_JOINTS", "2,8,12").split(",")]  # G1: hip yaw left/right, waist yaw
plain_blended = runner.blended


def blended_keeping_yaw(blend, recovering, prior, planned, clip=float("inf")):
    executed = plain_blended(blend, recovering, prior, planned, clip)
    executed[:, YAW] = planned[:, YAW]
    return executed


runner.blended = blended_keeping_yaw
sys.argv = ["evaluate.py"] + sys.argv[1:]
runpy.run_path(str(Path(__file__).resolve().parents[3] / "scripts" / "evaluate.py"), run_name="__main__")
