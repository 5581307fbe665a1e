"""Survival per cell counted from evaluate.py's episode lines (for runs cut before their suite.md):
python count_log.py LOG [LOG ...] -> prior, task, push, then RL / RGB survived of the episodes the log has."""
import re
import sys
from collections import defaultdict

LINE = re.compile(r"\] (\S+) (\S+) (.+?) seed (\d+) (rl|rgb): fell (True|False)")
for path in sys.argv[1:]:
    counts = defaultdict(lambda: {"rl": [0, 0], "rgb": [0, 0]})
    for line in open(path):
        m = LINE.search(line)
        if m:
            prior, task, push, _, kind, fell = m.groups()
            cell = counts[(prior, task, push)][kind]
            cell[0] += fell == "False"
            cell[1] += 1
    print(f"== {path}")
    for (prior, task, push), c in counts.items():
        print(f"{prior:8s} {task:18s} {push:40s} RL {c['rl'][0]}/{c['rl'][1]}  RGB {c['rgb'][0]}/{c['rgb'][1]}")
