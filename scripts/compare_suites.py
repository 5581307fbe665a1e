#!/usr/bin/env python
"""Two runs of one suite side by side: the cells whose verdict changed, and survival per push and in all.

    python scripts/compare_suites.py results/suite_defaults results/suite_variant [--out comparison.md]
Each argument is a suite run's folder (or its suite.json) from scripts/evaluate.py; each run is read against its
own pure RL (the "base RL" and "new RL" columns).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from rgb_warp.suite_compare import compare, comparison_text, load_cells


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("base", help="the reference run's folder or suite.json")
    p.add_argument("new", help="the variant's folder or suite.json")
    p.add_argument("--out", type=Path, help="also write the comparison here (markdown)")
    args = p.parse_args(argv)
    try:
        text = comparison_text(compare(load_cells(args.base), load_cells(args.new)))
    except (FileNotFoundError, ValueError) as error:  # a wrong folder or two runs of different grids
        p.error(str(error))
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
