"""The full grid's forward 40 N s cells, both priors, on the CPU: half the correction kept after every opening
(../2026-12-15h/cpu_forward40_blend05) against the correction bounded to 0.1 rad per joint after a push from behind
(cpu_forward40_clip01), each against its own run's pure RL (the same on this CPU), cell by cell.

    python forward_compare.py
"""
import json
from pathlib import Path

from rgb_warp.suite import fewer_survive_p, full, verdicts

HERE = Path(__file__).resolve().parent
RUNS = {"blend 0.5": HERE.parent / "2026-12-15h" / "cpu_forward40_blend05", "clip 0.1": HERE / "cpu_forward40_clip01"}


def main() -> None:
    cases = [c for c in full(5) if c.push.startswith("forward 40")]
    tables = {name: verdicts(cases, [json.loads(line) for line in open(folder / "runs.jsonl")])
              for name, folder in RUNS.items()}
    print("| prior | task | push | RL | " + " | ".join(f"RGB, {n}" for n in tables) + " |")
    print("|---|---|---|---|" + "---|" * len(tables))
    mark = lambda r: (f"{r['rgb_survived']}/5 {r['rgb_tracking']:.3g}" + ("" if r["holds"] else " **no**")
                      + (f" (p {fewer_survive_p(r['rgb_survived'], r['rl_survived'], 5):.2g})"
                         if r["rgb_survived"] < r["rl_survived"] else ""))
    for rows in zip(*tables.values()):
        first = rows[0]
        push = first["push"].split(" after")[0][15:]
        print(f"| {first['prior']} | {first['task']} | {push} | {first['rl_survived']}/5 {first['rl_tracking']:.3g} | "
              + " | ".join(mark(r) for r in rows) + " |")
    for name, rows in tables.items():
        for prior in ("fastsac", "ppo"):
            mine = [r for r in rows if r["prior"] == prior]
            fewer = [r for r in mine if r["rgb_survived"] < r["rl_survived"]]
            significant = [r for r in fewer if fewer_survive_p(r["rgb_survived"], r["rl_survived"], 5) < 0.05]
            print(f"{name}, {prior}: {sum(r['holds'] for r in mine)} of {len(mine)} hold; RGB survived "
                  f"{sum(r['rgb_survived'] for r in mine)} (RL {sum(r['rl_survived'] for r in mine)}) of "
                  f"{5 * len(mine)}; fewer survive in {len(fewer)} ({len(significant)} with p < 0.05)")


if __name__ == "__main__":
    main()
