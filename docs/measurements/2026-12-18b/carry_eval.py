"""Probe (not product code): scripts/evaluate.py with ../2026-12-18/carry_probe.py's patch of the batched runner
(each plan's mean carries CARRY x the last plan's correction to the prior's next target; CARRY_JOINTS all, legs
or upper). The package's option `--carry` (MPPIConfig.carry) does the same since this session.
Usage: CARRY=0.3 CARRY_JOINTS=upper python carry_eval.py <evaluate.py options, --workers 1 --engine batched>"""
import dataclasses
import os
import runpy
import sys
from pathlib import Path

import torch

from rgb_warp.batched import runner
from rgb_warp.factory import load_setup

CARRY = float(os.environ.get("CARRY", "0"))
JOINTS = os.environ.get("CARRY_JOINTS", "all")
original_plan = runner._Loop._plan
names = load_setup("fastsac").info.joint_names
LEGS = torch.tensor([("hip" in n or "knee" in n or "ankle" in n) for n in names], dtype=torch.float32)


def carried_plan(self, t, q_rl, generation, command, latest):
    if CARRY and latest is not None and latest.generation != generation:
        share = torch.full((q_rl.shape[1],), CARRY, dtype=q_rl.dtype, device=q_rl.device)
        if JOINTS != "all":
            legs = LEGS.to(q_rl.device)
            share = share * (legs if JOINTS == "legs" else 1 - legs)
        knots = share * (latest.knots - latest.prior_target[:, None]) + q_rl[:, None]
        latest = dataclasses.replace(latest, knots=knots, generation=generation)
    return original_plan(self, t, q_rl, generation, command, latest)


runner._Loop._plan = carried_plan
sys.argv = ["evaluate.py"] + sys.argv[1:]
runpy.run_path(str(Path(__file__).resolve().parents[3] / "scripts" / "evaluate.py"), run_name="__main__")
