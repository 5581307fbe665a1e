"""The full grid's FastSAC cells on the H100: the gate before the blend (blend 0, ../2026-12-15g) against the
gate keeping the planner's correction within 0.1 rad per joint after a push from behind (h100_full_fastsac_clip),
each against its own run's pure RL: cells that hold and survival deficits by push direction, the cells whose
verdict changed, and how many RGB episodes are the same.

    python grid_compare.py
"""
import json
from collections import Counter
from pathlib import Path

from rgb_warp.suite import full, record_key, verdicts

HERE = Path(__file__).resolve().parent
RUNS = {"blend 0 (15g)": HERE.parent / "2026-12-15g" / "h100_full_fastsac",
        "clip 0.1 (15i)": HERE / "h100_full_fastsac_clip"}


def load(folder: Path) -> list[dict]:
    return [json.loads(line) for line in open(folder / "runs.jsonl")]


def direction(push: str) -> str:
    return push.split(" ")[0]


def print_changes(tables: dict) -> None:
    """The cells whose verdict or RGB survival differs between two tables of verdicts."""
    print("cells whose verdict differs (RL | RGB survived, tracking):")
    for a, b in zip(*tables.values()):
        if a["holds"] != b["holds"] or a["rgb_survived"] != b["rgb_survived"]:
            cell = lambda r: (f"{r['rl_survived']}/5 {r['rl_tracking']:.3g} | {r['rgb_survived']}/5 "
                              f"{r['rgb_tracking']:.3g}{'' if r['holds'] else ' no'}")
            print(f"  {a['task']}, {a['push'].split(' after')[0]}: {cell(a)}  ->  {cell(b)}")


def main() -> None:
    cases = [c for c in full(5) if c.prior == "fastsac"]
    records = {name: load(folder) for name, folder in RUNS.items()}
    tables = {name: verdicts(cases, runs) for name, runs in records.items()}
    for name, rows in tables.items():
        held, fewer = Counter(), Counter()
        for r in rows:
            held[direction(r["push"])] += r["holds"]
            fewer[direction(r["push"])] += r["rgb_survived"] < r["rl_survived"]
        print(f"{name}: {sum(r['holds'] for r in rows)} of {len(rows)} cells hold; RGB survived "
              f"{sum(r['rgb_survived'] for r in rows)} (RL {sum(r['rl_survived'] for r in rows)}) of "
              f"{5 * len(rows)}; by push, hold / fewer survive: "
              + ", ".join(f"{d} {held[d]} / {fewer[d]}" for d in held))
    print_changes(tables)
    rgb = [{record_key(r): r["lateral_rmse"] for r in runs if r["controller"] == "rgb"} for runs in records.values()]
    same = sum(rgb[0][k] == rgb[1].get(k) for k in rgb[0])
    print(f"RGB episodes with the same lateral RMSE in both runs: {same} of {len(rgb[0])}")


if __name__ == "__main__":
    main()
