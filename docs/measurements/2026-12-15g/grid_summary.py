"""Summary of a (possibly partial) suite folder: cells complete, cells that hold, and the failing ones by kind.

    python grid_summary.py h100_full_fastsac [--suite full]
"""
import argparse
import collections
import json
from pathlib import Path

from rgb_warp.suite import SUITES, record_key, run_key, verdicts


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("folder")
    parser.add_argument("--suite", default="full")
    args = parser.parse_args()
    runs = [json.loads(line) for line in open(Path(args.folder) / "runs.jsonl")]
    have = {record_key(r) for r in runs}
    cases = SUITES[args.suite](5)
    complete = collections.defaultdict(list)
    for case in cases:
        complete[case.cell].append(case)
    cells = [c for group in complete.values() if all(run_key(c, k) in have for c in group for k in ("rl", "rgb"))
             for c in group]
    rows = verdicts(cells, runs)
    alive = {k: sum(r[f"{k}_survived"] for r in rows) for k in ("rl", "rgb")}
    episodes = sum(r["episodes"] for r in rows)
    holding = sum(r["holds"] for r in rows)
    print(f"{args.folder}: {len(rows)} complete cells of the grid's {len(complete)} (both priors); hold {holding}; "
          f"survived RL {alive['rl']}/{episodes}, RGB {alive['rgb']}/{episodes}")
    by_prior = collections.Counter((r["prior"], r["holds"]) for r in rows)
    print("  per prior (holds, fails):", {p: (by_prior[(p, True)], by_prior[(p, False)])
                                          for p in sorted({r["prior"] for r in rows})})
    survival = [r for r in rows if r["rgb_survived"] < r["rl_survived"]]
    print(f"  cells where RGB survives less often than RL: {len(survival)}")
    for r in survival:
        print(f"    {r['prior']} {r['task']} {r['push']}: RL {r['rl_survived']}/5, RGB {r['rgb_survived']}/5")
    tracking = [r for r in rows if not r["holds"] and r["rgb_survived"] >= r["rl_survived"]]
    print(f"  cells that fail on tracking only: {len(tracking)}")
    for r in tracking:
        print(f"    {r['prior']} {r['task']} {r['push']}: {r['metric']} RL {r['rl_tracking']:.4g}, "
              f"RGB {r['rgb_tracking']:.4g}")
    more = [r for r in rows if r["rgb_survived"] > r["rl_survived"]]
    print(f"  cells where RGB survives more often than RL: {len(more)}")


if __name__ == "__main__":
    main()
