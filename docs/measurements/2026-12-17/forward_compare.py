"""FastSAC's 22 forward 40 N s cells of the full grid on this CPU: the last defaults (quadratic costs,
../2026-12-15h/cpu_forward40_blend05, blend 0.5 on every opening then) against saturating costs (cpu_fs_forward40_sat),
the same seeds and the same pure RL bits: cells that hold, survival, and the cells whose verdict changed.

    python forward_compare.py
"""
import sys
from pathlib import Path

from rgb_warp.suite import full, verdicts

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "2026-12-15i"))
from grid_compare import load, print_changes  # noqa: E402

RUNS = {"quadratic, blend 0.5 (15h)": HERE.parent / "2026-12-15h" / "cpu_forward40_blend05",
        "saturating (17)": HERE / "cpu_fs_forward40_sat"}


def main() -> None:
    cases = [c for c in full(5) if c.prior == "fastsac" and c.push.startswith("forward 40")]
    tables = {name: verdicts(cases, load(folder)) for name, folder in RUNS.items()}
    for name, rows in tables.items():
        fewer = [r for r in rows if r["rgb_survived"] < r["rl_survived"]]
        significant = sum(r["survival_p"] < 0.05 for r in fewer)
        print(f"{name}: {sum(r['holds'] for r in rows)} of {len(rows)} cells hold; RGB survived "
              f"{sum(r['rgb_survived'] for r in rows)} (RL {sum(r['rl_survived'] for r in rows)}) of "
              f"{5 * len(rows)}; fewer survive in {len(fewer)} (p < 0.05: {significant})")
    print_changes(tables)


if __name__ == "__main__":
    main()
