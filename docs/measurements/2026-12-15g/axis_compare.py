"""The full grid's forward 40 N s cells: the default gate (H100 runs) against --recovery-axis no-forward (CPU run).

    python axis_compare.py   # reads h100_full_fastsac, h100_full_ppo_partial, cpu_forward40_noforward
"""
import json

from rgb_warp.suite import full, record_key, run_key, verdicts


def load(folder: str) -> list[dict]:
    return [json.loads(line) for line in open(f"{folder}/runs.jsonl")]


def main() -> None:
    default = load("h100_full_fastsac") + load("h100_full_ppo_partial")
    no_forward = load("cpu_forward40_noforward")
    have = {record_key(r) for r in default} & {record_key(r) for r in no_forward}
    cases = [c for c in full(5) if c.push.startswith("forward 40")
             and all(run_key(c, k) in have for k in ("rl", "rgb"))]
    cells = {}
    for case in cases:
        cells.setdefault(case.cell, []).append(case)
    cases = [c for group in cells.values() if len(group) == 5 for c in group]
    a, b = verdicts(cases, default), verdicts(cases, no_forward)
    print("| prior | task | push | RL survived / tracking | default: RGB | no-forward: RGB |")
    print("|---|---|---|---|---|---|")
    for x, y in zip(a, b):
        mark = lambda r: f"{r['rgb_survived']}/5 {r['rgb_tracking']:.3g}{'' if r['holds'] else ' **no**'}"
        push = x["push"].split(" after")[0][15:]  # "@ phase 0.50" or "@ 3 s"
        print(f"| {x['prior']} | {x['task']} | {push} | {x['rl_survived']}/5 {x['rl_tracking']:.3g} "
              f"(CPU {y['rl_survived']}/5 {y['rl_tracking']:.3g}) | {mark(x)} | {mark(y)} |")
    for name, rows in (("default (H100)", a), ("no-forward (CPU)", b)):
        print(f"{name}: {sum(r['holds'] for r in rows)} of {len(rows)} hold; RGB survived "
              f"{sum(r['rgb_survived'] for r in rows)}, RL {sum(r['rl_survived'] for r in rows)} of {5 * len(rows)}; "
              f"cells where RGB survives less often: {sum(r['rgb_survived'] < r['rl_survived'] for r in rows)}")


if __name__ == "__main__":
    main()
