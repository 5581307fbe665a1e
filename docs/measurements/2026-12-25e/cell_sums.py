"""A suite run's cells summed per task group (walks, lanes, turns, standing, squat) from its suite.json, and the
cells that fail listed:

    python docs/measurements/2026-12-25e/cell_sums.py docs/measurements/2026-12-25e/gpu/full_ppo/suite.json
"""
import collections
import json
import sys

cells = json.load(open(sys.argv[1]))["cells"]
group = lambda task: "lanes" if task.startswith("lane") else "turns" if task.startswith("turn") else task
sums = collections.defaultdict(collections.Counter)
for c in cells:
    for g in (group(c["task"]), "all"):
        s = sums[g]
        s["cells"] += 1
        s["hold"] += c["holds"]
        s["episodes"] += c["episodes"]
        s["rl survived"] += c["rl_survived"]
        s["rgb survived"] += c["rgb_survived"]
        s["rgb < rl"] += c["rgb_survived"] < c["rl_survived"]
        s["p < 0.05"] += (c["survival_p"] or 1.0) < 0.05
for g, s in sums.items():
    print(f"{g}: " + ", ".join(f"{k} {v}" for k, v in s.items()))
print("\nfailing cells: task, push, survived RL / RGB, metric RL / RGB, other metrics RL / RGB")
for c in cells:
    if not c["holds"]:
        print(f"  {c['task']}, {c['push']}, {c['rl_survived']}/{c['rgb_survived']} of {c['episodes']}, "
              f"{c['metric']} {c['rl_tracking']:.4g} / {c['rgb_tracking']:.4g}, {c['rl_others']} / {c['rgb_others']}")
