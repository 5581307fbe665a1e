"""Two suite.md tables of the same grid side by side: cells that hold in one and not the other, survival summed.

    python compare_grids.py BASE.md NEW.md
"""
import sys


def cells(path):
    rows = {}
    for line in open(path):
        parts = [p.strip() for p in line.split("|")[1:-1]]
        if len(parts) == 12 and parts[0] not in ("prior", "---"):
            rows[tuple(parts[:3])] = parts
    return rows


def survived(text):
    a, b = text.split("/")
    return int(a), int(b)


base, new = cells(sys.argv[1]), cells(sys.argv[2])
common = [k for k in base if k in new]
totals = {"base RL": 0, "base RGB": 0, "new RL": 0, "new RGB": 0, "episodes": 0}
for key in common:
    b, n = base[key], new[key]
    totals["base RL"] += survived(b[3])[0]
    totals["base RGB"] += survived(b[4])[0]
    totals["new RL"] += survived(n[3])[0]
    totals["new RGB"] += survived(n[4])[0]
    totals["episodes"] += survived(b[3])[1]
    if b[9] != n[9]:
        print(f"{' / '.join(key)}: base {b[3]} {b[4]} {b[7]} {b[8]} {b[9]} -> new {n[3]} {n[4]} {n[7]} {n[8]} {n[9]}")
held = lambda rows: sum(rows[k][9] == "yes" for k in common)  # noqa: E731
print(f"cells {len(common)}: hold base {held(base)}, new {held(new)}; survived {totals}")

# survival per push over the tasks (RL / RGB, base -> new)
by_push = {}
for key in common:
    sums = by_push.setdefault(key[2].replace(" after 3 s", ""), [0, 0, 0, 0, 0])
    for i, text in enumerate((base[key][3], base[key][4], new[key][3], new[key][4])):
        sums[i] += survived(text)[0]
    sums[4] += survived(base[key][3])[1]
for push, (brl, brgb, nrl, nrgb, n) in by_push.items():
    if (brl, brgb, nrl, nrgb) != (n, n, n, n):
        print(f"{push:32s} of {n}: base RL {brl} RGB {brgb}   new RL {nrl} RGB {nrgb}")
