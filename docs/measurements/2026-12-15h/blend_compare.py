"""Slices of the full grid with the gate's blend against the earlier gate (blend 0), each against its own run's
pure RL, cell by cell.

    python blend_compare.py forward   # forward 40 N s, both priors: blend 0 (H100, ../2026-12-15g), no-forward
                                      # (CPU, ../2026-12-15g) and blend 0.5 (CPU, cpu_forward40_blend05)
    python blend_compare.py lateral   # FastSAC left/right/backward 40 N s: blend 0 (H100) and blend 0.5 (H200,
                                      # h200_fastsac_blend05_40)
"""
import json
import sys
from pathlib import Path

from rgb_warp.suite import full, record_key, run_key, verdicts

HERE = Path(__file__).resolve().parent
EARLIER = HERE.parent / "2026-12-15g"


def load(*folders: Path) -> list[dict]:
    return [json.loads(line) for folder in folders for line in open(folder / "runs.jsonl")]


def main() -> None:
    default = load(EARLIER / "h100_full_fastsac", EARLIER / "h100_full_ppo_partial")
    if sys.argv[1:] == ["lateral"]:
        runs = {"blend 0 (H100)": default, "blend 0.5 (H200)": load(HERE / "h200_fastsac_blend05_40")}
    else:
        runs = {"blend 0 (H100)": default, "no-forward (CPU)": load(EARLIER / "cpu_forward40_noforward"),
                "blend 0.5 (CPU)": load(HERE / "cpu_forward40_blend05")}
    have = set.intersection(*({record_key(r) for r in records} for records in runs.values()))
    cells = {}
    for case in full(5):
        if all(run_key(case, k) in have for k in ("rl", "rgb")):
            cells.setdefault(case.cell, []).append(case)
    cases = [c for group in cells.values() if len(group) == 5 for c in group]
    tables = {name: verdicts(cases, records) for name, records in runs.items()}
    names = list(tables)
    print(f"{len(cases) // 5} cells (those every run has, all 5 seeds)")
    print("| prior | task | push | " + " | ".join(f"{n}: RL | RGB" for n in names) + " |")
    print("|---|---|---|" + "---|---|" * len(names))
    mark = lambda r, k: f"{r[k + '_survived']}/5 {r[k + '_tracking']:.3g}"
    for rows in zip(*tables.values()):
        first = rows[0]
        push = first["push"].split(" after")[0][15:]  # "@ phase 0.50" or "@ 3 s"
        cols = " | ".join(f"{mark(r, 'rl')} | {mark(r, 'rgb')}{'' if r['holds'] else ' **no**'}" for r in rows)
        print(f"| {first['prior']} | {first['task']} | {push} | {cols} |")
    for name, rows in tables.items():
        print(f"{name}: {sum(r['holds'] for r in rows)} of {len(rows)} hold; RGB survived "
              f"{sum(r['rgb_survived'] for r in rows)}, RL {sum(r['rl_survived'] for r in rows)} of {5 * len(rows)}; "
              f"cells where RGB survives less often: {sum(r['rgb_survived'] < r['rl_survived'] for r in rows)}; "
              f"tracking only: {sum(r['rgb_survived'] >= r['rl_survived'] and not r['holds'] for r in rows)}")


if __name__ == "__main__":
    main()
