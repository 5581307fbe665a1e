"""The full grid's PPO cells on the H100 with saturating task costs (h100_full_ppo_sat, the defaults of commit
4307a6e) against the last PPO grid (../2026-12-15g/h100_full_ppo_partial: blend 0, quadratic costs,
stopped for time after 200 cells), each against its own run's pure RL, on the cells both ran in full: cells that
hold, survival, survival deficits, by push direction, and the cells whose verdict changed.

    python ppo_compare.py
"""
import json
from collections import Counter
from pathlib import Path

from rgb_warp.suite import KINDS, full, run_key, verdicts

HERE = Path(__file__).resolve().parent
RUNS = {"blend 0, quadratic (15g)": HERE.parent / "2026-12-15g" / "h100_full_ppo_partial",
        "saturating costs (17)": HERE / "h100_full_ppo_sat"}


def load(folder: Path) -> list[dict]:
    return [json.loads(line) for line in open(folder / "runs.jsonl")]


def summary(name: str, rows: list[dict]) -> None:
    held, fewer = Counter(), Counter()
    for r in rows:
        held[r["push"].split(" ")[0]] += r["holds"]
        fewer[r["push"].split(" ")[0]] += r["rgb_survived"] < r["rl_survived"]
    print(f"{name}: {sum(r['holds'] for r in rows)} of {len(rows)} cells hold; RGB survived "
          f"{sum(r['rgb_survived'] for r in rows)} (RL {sum(r['rl_survived'] for r in rows)}) of {5 * len(rows)}; "
          f"fewer survive in {sum(fewer.values())} (p < 0.05: {sum(r['survival_p'] < 0.05 for r in rows)}); "
          "by push, hold / fewer: " + ", ".join(f"{d} {held[d]} / {fewer[d]}" for d in held))


def main() -> None:
    cases = [c for c in full(5) if c.prior == "ppo"]
    records = {name: load(folder) for name, folder in RUNS.items()}
    summary("saturating costs, all cells", verdicts(cases, records["saturating costs (17)"]))
    keys = [{run_key_of(r) for r in runs} for runs in records.values()]
    cells = {c.cell for c in cases}
    complete = {cell for cell in cells
                if all(run_key(c, k) in ks for ks in keys for c in cases if c.cell == cell for k in KINDS)}
    common = [c for c in cases if c.cell in complete]
    tables = {name: verdicts(common, runs) for name, runs in records.items()}
    print(f"cells both grids ran in full: {len(complete)}")
    for name, rows in tables.items():
        summary(name, rows)
    print("cells whose verdict differs (RL | RGB survived, tracking):")
    for a, b in zip(*tables.values()):
        if a["holds"] != b["holds"] or a["rgb_survived"] != b["rgb_survived"]:
            cell = lambda r: (f"{r['rl_survived']}/5 {r['rl_tracking']:.3g} | {r['rgb_survived']}/5 "
                              f"{r['rgb_tracking']:.3g}{'' if r['holds'] else ' no'}")
            print(f"  {a['task']}, {a['push'].split(' after')[0]}: {cell(a)}  ->  {cell(b)}")


def run_key_of(record: dict) -> tuple:
    return record["policy"], record["experiment"], record["push"], record["seed"], record["controller"]


if __name__ == "__main__":
    main()
