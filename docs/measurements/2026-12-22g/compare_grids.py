"""Two suite.md tables of the same grid side by side (the GPU runs brought back suite.md only), through the
package's comparison (scripts/compare_suites.py does the same from suite.json):

    python compare_grids.py BASE.md NEW.md
"""
import math
import sys

from rgb_warp.suite_compare import compare, comparison_text


def cells(path):
    rows = []
    for line in open(path):
        parts = [p.strip() for p in line.split("|")[1:-1]]
        if len(parts) == 12 and parts[0] not in ("prior", "---"):
            (rl, n), (rgb, _) = (map(int, parts[i].split("/")) for i in (3, 4))
            tracking = [math.nan if v == "nan" else float(v) for v in parts[7:9]]
            rows.append({"prior": parts[0], "task": parts[1], "push": parts[2], "episodes": n, "rl_survived": rl,
                         "rgb_survived": rgb, "rl_tracking": tracking[0], "rgb_tracking": tracking[1],
                         "holds": parts[9] == "yes"})
    return rows


print(comparison_text(compare(cells(sys.argv[1]), cells(sys.argv[2]))))
