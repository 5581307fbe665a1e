"""Every cell of two suite runs side by side: python side_by_side.py RUN_A RUN_B (folders with suite.json)."""
import json
import sys

a, b = (json.load(open(p + "/suite.json"))["cells"] for p in sys.argv[1:3])
key = lambda c: (c["prior"], c["task"], c["push"])
other = {key(c): c for c in b}
print("| prior | task | push | RL (A) | RGB (A) | RL (B) | RGB (B) |")
print("|---|---|---|---|---|---|---|")
for c in a:
    d = other[key(c)]
    show = lambda x, who: f"{x[who + '_survived']}; {x[who + '_tracking']:.4g}" + (
        "" if who == "rl" or x["holds"] else " (fails)")
    push = c["push"].replace(" after 3 s", "")
    print(f"| {c['prior']} | {c['task']} | {push} | {show(c, 'rl')} | {show(c, 'rgb')} | {show(d, 'rl')} | "
          f"{show(d, 'rgb')} |")
