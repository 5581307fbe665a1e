"""Probe (not product code): scripts/evaluate.py (--workers 1 --engine batched) with the lateral command guidance
off while the recovery gate is open: the prior then gets the task's command, as pure RL does, until the gate closes.
Usage: python gate_guidance_eval.py <evaluate.py options>"""
import runpy
import sys
from pathlib import Path

import torch

from rgb_warp.batched import runner
from rgb_warp.prior import POLICY_DT

guided = runner._Loop._command


def command_unguided_in_the_gate(self, k, qpos):
    command = guided(self, k, qpos)
    if self.guidance is None or getattr(self, "gate", None) is None or self.gate.until is None:
        return command
    recovering = (k * POLICY_DT <= self.gate.until + 1e-9).to(command.device)
    return torch.where(recovering[:, None], self.commands[k], command)


runner._Loop._command = command_unguided_in_the_gate
sys.argv = ["evaluate.py"] + sys.argv[1:]
runpy.run_path(str(Path(__file__).resolve().parents[3] / "scripts" / "evaluate.py"), run_name="__main__")
