"""A suite.md table of an earlier GPU run (those runs kept only suite.md) against a run's suite.json, on the cells
both have, through the package's comparison (scripts/compare_suites.py does it for two suite.json):

    git show HEAD:docs/measurements/2026-12-24/gpu/ppo_grid_g3p05.md > /tmp/ppo24.md
    python docs/measurements/2026-12-25e/compare_with_md.py /tmp/ppo24.md docs/measurements/2026-12-25e/gpu/full_ppo
The second folder's suite.json is written by `evaluate.py ... --report --out FOLDER`.
"""
import math
import sys

from rgb_warp.suite_compare import compare, comparison_text, load_cells


def table_cells(path):
    """The cells of a suite.md table, read by its header's column names."""
    rows, header = [], None
    for line in open(path):
        parts = [p.strip() for p in line.split("|")[1:-1]]
        if not parts or set(parts[0]) <= {"-"}:
            continue
        if parts[0] == "prior":
            header = {name: i for i, name in enumerate(parts)}
            continue
        if header is None or len(parts) != len(header) or "holds" not in header:
            header = None if len(parts) != len(header or {}) else header
            continue
        cell = {name: parts[header[name]] for name in ("prior", "task", "push")}
        (rl, n), (rgb, _) = (map(int, parts[header[k]].split("/")) for k in ("survived RL", "survived RGB"))
        value = lambda v: math.nan if v in ("nan", "") else float(v)
        cell.update(episodes=n, rl_survived=rl, rgb_survived=rgb, rl_tracking=value(parts[header["RL"]]),
                    rgb_tracking=value(parts[header["RGB"]]), holds=parts[header["holds"]] == "yes")
        rows.append(cell)
    return rows


print(comparison_text(compare(table_cells(sys.argv[1]), load_cells(sys.argv[2]))))
