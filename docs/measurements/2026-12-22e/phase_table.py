"""Survival per gait phase, RL / RGB, from a phase sweep's log (phase_sweep.py prints every episode as it ends;
the log is what came back of a run cut short), and over all phases with the one-sided Fisher exact p-value of RGB
surviving less often:  python phase_table.py phases_s16.log"""
import re
import sys
from collections import defaultdict

from rgb_warp.suite import fewer_survive_p

LINE = re.compile(r"\] (\w+) (\S+) forward 40 N s @ phase (\S+) after 3 s seed (\d+) (rl|rgb): fell (\w+)")
survived = defaultdict(lambda: defaultdict(dict))  # (prior, task) -> phase -> (controller, seed) -> survived
for m in map(LINE.search, open(sys.argv[1])):
    if m:
        prior, task, phase, seed, controller, fell = m.groups()
        survived[(prior, task)][phase][(controller, int(seed))] = fell == "False"
phases = sorted({p for r in survived.values() for p in r})
print("RL / RGB survived, seeds that both finished (of 16)\n")
print("| prior | task | " + " | ".join(f"phase {p}" for p in phases) + " | all phases RL / RGB | p (fewer) |")
print("|---" * (len(phases) + 4) + "|")
for (prior, task), by_phase in survived.items():
    cells, rl_all, rgb_all, n_all = [], 0, 0, 0
    for p in phases:
        runs = by_phase.get(p, {})
        seeds = sorted({s for c, s in runs if ("rl", s) in runs and ("rgb", s) in runs})
        rl, rgb = sum(runs[("rl", s)] for s in seeds), sum(runs[("rgb", s)] for s in seeds)
        cells.append(f"{rl} / {rgb}" + ("" if len(seeds) == 16 else f" (of {len(seeds)})"))
        rl_all, rgb_all, n_all = rl_all + rl, rgb_all + rgb, n_all + len(seeds)
    p = fewer_survive_p(rgb_all, rl_all, n_all) if n_all else 1.0
    print(f"| {prior} | {task} | {' | '.join(cells)} | {rl_all} / {rgb_all} of {n_all} | {p:.2g} |")
