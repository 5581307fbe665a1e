"""Probe (not product code): scripts/evaluate.py (--workers 1 --engine batched, one batch of RGB episodes) with the
recovery gate's hand-over smoothed: when the gate opens, the correction executed just before is frozen and decays
to zero with time constant DECAY_TAU [s], instead of vanishing in one step (the live correction's blend is kept).
Usage: DECAY_TAU=0.1 python decay_eval.py <evaluate.py options>"""
import os
import runpy
import sys
from pathlib import Path

import torch

from rgb_warp.batched import runner

TAU = float(os.environ.get("DECAY_TAU", "0.1"))
DT = 0.002  # the world's step: blended runs once per step
S = {}


def decayed_blend(blend, recovering, prior, planned, clip=float("inf")):
    correction = planned - prior
    if "last" not in S or S["last"].shape != correction.shape:
        E = correction.shape[0]
        S.update(last=torch.zeros_like(correction), frozen=torch.zeros_like(correction),
                 age=torch.zeros(E, dtype=correction.dtype), was=torch.zeros(E, dtype=torch.bool))
    opening = recovering & ~S["was"]
    S["frozen"] = torch.where(opening[:, None], S["last"], S["frozen"])
    S["age"] = torch.where(recovering, S["age"] + DT, torch.zeros_like(S["age"]))
    decay = torch.exp(-S["age"] / TAU)[:, None]
    b = blend[:, None].to(correction.dtype)
    kept = (b * correction + (1 - b) * decay * S["frozen"]).clamp(-clip, clip)
    S["last"] = torch.where(recovering[:, None], S["last"], correction)
    S["was"] = recovering.clone()
    return torch.where(recovering[:, None], prior + kept, planned)


runner.blended = decayed_blend
sys.argv = ["evaluate.py"] + sys.argv[1:]
runpy.run_path(str(Path(__file__).resolve().parents[3] / "scripts" / "evaluate.py"), run_name="__main__")
