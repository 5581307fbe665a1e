"""Two runs of one suite side by side (a controller variant against the defaults, each beside its own pure RL):
the cells whose verdict changed and the episodes survived, summed per push and in all.

Each run brings its own RL: on the GPU MuJoCo Warp's batched contacts are not bit-reproducible, so RL's counts of
the same cells move between runs too, and a variant is read against the RL of its own run.
"""
from __future__ import annotations

import json
from pathlib import Path

KEY = ("prior", "task", "push")


def load_cells(path) -> list[dict]:
    """The per-cell verdicts of a suite run: its suite.json, or the folder holding it."""
    path = Path(path)
    if path.is_dir():
        path = path / "suite.json"
    if not path.is_file():
        raise FileNotFoundError(f"no suite results at {path} (a suite.json written by scripts/evaluate.py)")
    data = json.loads(path.read_text())
    if not isinstance(data, dict) or "cells" not in data:
        raise ValueError(f"{path} is not a suite.json written by scripts/evaluate.py (it has no 'cells')")
    return data["cells"]


def compare(base: list[dict], new: list[dict]) -> dict:
    """The cells both runs have: those whose verdict (``holds``) changed, survival summed per push and in all."""
    new_by_key = {tuple(c[k] for k in KEY): c for c in new}
    pairs = [(c, new_by_key[key]) for c in base if (key := tuple(c[k] for k in KEY)) in new_by_key]
    if not pairs:
        raise ValueError("the two suite runs have no cell in common (prior, task, push)")
    for b, n in pairs:
        if b["episodes"] != n["episodes"]:
            raise ValueError(f"cell {tuple(b[k] for k in KEY)}: {b['episodes']} episodes in one run, "
                             f"{n['episodes']} in the other (run both with the same seeds)")
    per_push: dict[str, dict] = {}
    total = _survival_sums()
    for b, n in pairs:
        for sums in (per_push.setdefault(b["push"], _survival_sums()), total):
            sums["episodes"] += b["episodes"]
            for run, cell in (("base", b), ("new", n)):
                sums[run][0] += cell["rl_survived"]
                sums[run][1] += cell["rgb_survived"]
    return {"cells": len(pairs),
            "holds": (sum(b["holds"] for b, _ in pairs), sum(n["holds"] for _, n in pairs)),
            "changed": [(b, n) for b, n in pairs if b["holds"] != n["holds"]],
            "per_push": per_push, "total": total}


def _survival_sums() -> dict:
    return {"episodes": 0, "base": [0, 0], "new": [0, 0]}  # [RL, RGB] survived per run


def _cell_text(cell: dict) -> str:
    return (f"{cell['rl_survived']}/{cell['episodes']} {cell['rgb_survived']}/{cell['episodes']}, "
            f"{cell['rl_tracking']:.4g} {cell['rgb_tracking']:.4g} ({'holds' if cell['holds'] else 'fails'})")


def comparison_text(result: dict) -> str:
    """Markdown: the changed cells (survived RL RGB, tracking RL RGB), then survival per push and in all."""
    lines = [f"{result['cells']} cells in both runs; holding: base {result['holds'][0]}, new {result['holds'][1]}", ""]
    if result["changed"]:
        lines += ["| prior | task | push | base: survived RL RGB, tracking RL RGB | new |", "|---|---|---|---|---|"]
        lines += [f"| {b['prior']} | {b['task']} | {b['push']} | {_cell_text(b)} | {_cell_text(n)} |"
                  for b, n in result["changed"]]
        lines.append("")
    lines += ["| push | episodes | base RL | base RGB | new RL | new RGB |", "|---|---|---|---|---|---|"]
    rows = [*result["per_push"].items(), ("all", result["total"])]
    lines += [f"| {push} | {s['episodes']} | {s['base'][0]} | {s['base'][1]} | {s['new'][0]} | {s['new'][1]} |"
              for push, s in rows]
    return "\n".join(lines)
