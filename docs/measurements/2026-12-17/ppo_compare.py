"""The full grid's PPO cells on the H100 with saturating task costs (h100_full_ppo_sat, the defaults of commit
4307a6e) against the last PPO grid (../2026-12-15g/h100_full_ppo_partial: blend 0, quadratic costs,
stopped for time after 200 cells), each against its own run's pure RL, on the cells both ran in full: cells that
hold, survival, survival deficits, by push direction, and the cells whose verdict changed.

    python ppo_compare.py
"""
import sys
from collections import Counter
from pathlib import Path

from rgb_warp.suite import KINDS, full, record_key, run_key, verdicts

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "2026-12-15i"))
from grid_compare import load, print_changes  # noqa: E402

RUNS = {"blend 0, quadratic (15g)": HERE.parent / "2026-12-15g" / "h100_full_ppo_partial",
        "saturating costs (17)": HERE / "h100_full_ppo_sat"}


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
    keys = [{record_key(r) for r in runs} for runs in records.values()]
    cells = {c.cell for c in cases}
    complete = {cell for cell in cells
                if all(run_key(c, k) in ks for ks in keys for c in cases if c.cell == cell for k in KINDS)}
    common = [c for c in cases if c.cell in complete]
    tables = {name: verdicts(common, runs) for name, runs in records.items()}
    print(f"cells both grids ran in full: {len(complete)}")
    for name, rows in tables.items():
        summary(name, rows)
    print_changes(tables)


if __name__ == "__main__":
    main()
