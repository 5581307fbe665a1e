"""The full grid's FastSAC cells at the defaults of commit a1ec5ba (saturating task costs, blend 0.5 after pushes
from behind; h200_full_fastsac_sat, an H200) against the two earlier FastSAC grids on an H100 (quadratic costs:
blend 0, ../2026-12-15g/h100_full_fastsac; clip 0.1 rad with blend 1, ../2026-12-15i/h100_full_fastsac_clip), each
against its own run's pure RL: cells that hold, survival, deficits by push direction, and the changed verdicts.

    python fs_compare.py
"""
import sys
from pathlib import Path

from rgb_warp.suite import full, verdicts

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "2026-12-15i"))
sys.path.insert(0, str(HERE.parent / "2026-12-17"))
from grid_compare import load, print_changes  # noqa: E402
from ppo_compare import summary  # noqa: E402

RUNS = {"blend 0, quadratic (15g, H100)": HERE.parent / "2026-12-15g" / "h100_full_fastsac",
        "clip 0.1, quadratic (15i, H100)": HERE.parent / "2026-12-15i" / "h100_full_fastsac_clip",
        "saturating costs (17b, H200)": HERE / "h200_full_fastsac_sat"}


def main() -> None:
    cases = [c for c in full(5) if c.prior == "fastsac"]
    tables = {name: verdicts(cases, load(folder)) for name, folder in RUNS.items()}
    for name, rows in tables.items():
        summary(name, rows)
    names = list(tables)
    for before in names[:2]:
        print(f"\n{before} -> {names[2]}")
        print_changes({n: tables[n] for n in (before, names[2])})


if __name__ == "__main__":
    main()
