#!/usr/bin/env python
"""The robustness suite: pure RL and RGB on the same seeds over priors x tasks x pushes (see rgb_warp/suite.py).

    python scripts/evaluate.py --suite robust              # CPU default grid, 5 seeds
    python scripts/evaluate.py --suite full --workers 8    # the full grid
    python scripts/evaluate.py --suite full --backend warp         # on a GPU: batches of episodes (--engine)
    python scripts/evaluate.py --suite full --backend warp --ray   # on Ray: one batch per GPU at a time
Writes <out>/suite.json (every episode and the per-cell verdicts), suite.md (the table) and suite.png (heat map).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, replace
from datetime import datetime
from pathlib import Path

from rgb_warp.config import LoopConfig, parse_cost_param
from rgb_warp.mppi import MPPIConfig
from rgb_warp.options import add_arguments, from_args, nonnegative, positive
from rgb_warp.robustness import RobustnessConfig
from rgb_warp.suite import (
    ENGINES,
    KINDS,
    SUITES,
    SYNC,
    complete_cases,
    heat_map,
    markdown_table,
    over_the_stride,
    record_key,
    run_key,
    run_suite,
    stride_table,
    survival_summary,
    verdicts,
)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--suite", default="robust", choices=sorted(SUITES))
    p.add_argument("--seeds", type=positive(int), help="seeds per cell (default 5; the smoke suite has one)")
    p.add_argument("--phases", type=positive(int),
                   help="the full suite: push the walks at this many evenly spaced gait phases (default 2: 0, 0.5)")
    p.add_argument("--backend", default="mujoco", choices=["mujoco", "warp"])
    p.add_argument("--workers", type=positive(int), default=1, help="episodes in parallel processes")
    p.add_argument("--engine", default="auto", choices=["auto", *ENGINES],
                   help="batched: episodes stepped together (rgb_warp.batched; sync, paper's mode); episodes: one "
                        "at a time; auto: batched unless --prior-in-loop or --workers > 1")
    p.add_argument("--batch-size", type=positive(int), default=64, help="episodes per batch (batched engine)")
    p.add_argument("--concurrent-batches", type=positive(int), default=1, metavar="K",
                   help="batched engine: K batches at once, each in its own thread and CUDA stream (a GPU's pushed "
                        "batches are latency-bound)")
    p.add_argument("--out", type=Path, help="output folder (default results/suite-<date-time>)")
    p.add_argument("--priors", nargs="+", help="only these priors")
    p.add_argument("--tasks", nargs="+", help="only these tasks (names as in suite.md, e.g. turn_+0.50 squat)")
    p.add_argument("--pushes", nargs="+", help="only pushes whose label starts so (e.g. none, 'left 40')")
    p.add_argument("--cost-param", nargs="+", default=[], metavar="TERM.PARAM=VALUE",
                   help="override a cost parameter in every task of the grid that has the term (as run_warp.py's, "
                        "e.g. lateral_position.saturation=0.2)")
    p.add_argument("--resume", action="store_true",
                   help="keep the episodes in <out>/runs.jsonl (a suite cut short, same settings) and run the rest")
    p.add_argument("--rl-from", type=Path, metavar="FOLDER",
                   help="take the pure-RL episodes from an earlier suite's folder (its runs.jsonl, else suite.json) "
                        "of the same grid, and run only RGB: an A/B of RGB settings on the same RL episodes")
    p.add_argument("--stop-after", type=nonnegative, metavar="SECONDS",
                   help="start no batch (or episode) after this many seconds of the run; the first always runs. "
                        "The table covers the complete cells; --resume goes on (for time-limited jobs)")
    p.add_argument("--report", action="store_true",
                   help="run nothing: write the table of the cells complete in <out>/runs.jsonl (kept as by "
                        "--resume: the same settings)")
    cluster = p.add_argument_group("Ray (pip install -e \".[cluster]\"): episodes as Ray tasks, across GPUs")
    cluster.add_argument("--ray", action="store_true", help="run the episodes on Ray (local unless --ray-address)")
    cluster.add_argument("--ray-address", help="a Ray cluster's address (e.g. auto, ray://host:10001)")
    cluster.add_argument("--gpus-per-episode", type=float, default=None,
                         help="GPU share of an episode (default: 1 with --backend warp, else 0)")
    add_arguments(p.add_argument_group("a plan delay: async planners' latency, simulated in sync mode (episodes "
                                       "engine)"), LoopConfig, "loop.",
                  only=("plan_delay", "planner_threads", "delay_compensation"))
    add_arguments(p.add_argument_group("planner"), MPPIConfig, "planner.")
    add_arguments(p, RobustnessConfig, "robustness.")  # groups: recovery, guidance
    args = p.parse_args(argv)
    try:
        planner = from_args(MPPIConfig, args, "planner.")
        robustness = from_args(RobustnessConfig, args, "robustness.")
        loop = replace(from_args(LoopConfig, args, "loop."), mode="sync")
    except ValueError as exc:
        p.error(f"invalid option: {exc}")
    engine = args.engine
    if engine == "auto":  # on the CPU too: the same episodes bit for bit, 1.7x faster at 16 (README)
        batchable = not planner.prior_in_loop and args.workers == 1 and loop.plan_delay == 0
        engine = "batched" if batchable else "episodes"
    if engine == "batched" and loop.plan_delay > 0:
        p.error("--engine batched: a --plan-delay runs episode by episode (--engine episodes)")
    if engine == "batched" and planner.prior_in_loop:
        p.error("--engine batched: the prior-in-the-loop mode runs episode by episode (--engine episodes)")
    if engine == "batched" and args.workers > 1:
        p.error("--workers runs single episodes in processes; the batched engine runs one batch at a time")
    if args.concurrent_batches > 1 and (engine != "batched" or args.ray):
        p.error("--concurrent-batches: only the batched engine run here (not --engine episodes or --ray)")
    if args.stop_after is not None and (args.ray or args.workers > 1):
        p.error("--stop-after: only a run of one batch or episode at a time (not --ray or --workers > 1)")
    if args.suite == "smoke" and args.seeds is not None:
        p.error("--seeds: the smoke suite has one seed")
    if args.phases is not None and args.suite != "full":
        p.error("--phases: only the full suite pushes at gait phases")
    sizes = {k: v for k, v in (("seeds", args.seeds), ("phases", args.phases)) if v is not None}
    try:
        cases = SUITES[args.suite](**sizes)
        cases = with_cost_params(select(cases, args.priors, args.tasks, args.pushes), args.cost_param)
    except ValueError as exc:
        p.error(str(exc))
    if args.resume and args.out is None:
        p.error("--resume needs --out: the folder of the suite to go on with")
    if args.report and args.out is None:
        p.error("--report needs --out: the folder of the suite to write the table of")
    out = args.out or Path("results") / datetime.now().strftime("suite-%Y%m%d-%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    settings = {"suite": args.suite, "seeds": sorted({c.seed for c in cases}), "planner": asdict(planner),
                "robustness": asdict(robustness), "backend": args.backend}
    if args.cost_param:  # only when given: folders written before the option resume as they are
        settings["cost_params"] = args.cost_param
    if args.phases is not None:  # the same
        settings["phases"] = args.phases
    if loop != SYNC:  # the same
        settings["loop"] = asdict(loop)
    try:
        earlier = earlier_runs(out, settings) if args.resume or args.report else []
        if args.rl_from is not None:
            have = {record_key(r) for r in earlier}
            earlier += [r for r in rl_runs(args.rl_from, settings) if record_key(r) not in have]
    except ValueError as exc:
        p.error(str(exc))
    wanted = {run_key(case, kind) for case in cases for kind in KINDS}
    kept = [r for r in earlier if record_key(r) in wanted]  # others (e.g. another prior's) stay in the file
    (out / "settings.json").write_text(json.dumps(settings, indent=1, default=str))
    done = frozenset(record_key(r) for r in kept)
    at_once = f", {args.concurrent_batches} at once" if args.concurrent_batches > 1 else ""
    where = ("on Ray" if args.ray else f"{args.workers} workers") + f", engine {engine}" + \
        (f" (batches of {args.batch_size}{at_once})" if engine == "batched" else "")
    delayed = f"; {loop}" if loop != SYNC else ""
    print(f"suite {args.suite}: {len(cases)} cases x (RL, RGB), {where}; planner {planner}; {robustness}{delayed}",
          flush=True)
    if args.resume or args.report:
        others = f" ({len(earlier) - len(kept)} of other cells stay in it)" if len(earlier) > len(kept) else ""
        print(f"resumed: {len(kept)} episodes kept from {out / 'runs.jsonl'}{others}", flush=True)
    if args.rl_from is not None:
        print(f"pure RL: {sum(r['controller'] == 'rl' for r in kept)} episodes kept from {args.rl_from}", flush=True)
    start = time.perf_counter()
    if args.report:
        complete = complete_cases(cases, kept)
        print(f"--report: {len(complete)} of {len(cases)} cases complete in {out / 'runs.jsonl'}", flush=True)
        if not complete:
            p.error(f"--report: no cell of this grid is complete in {out / 'runs.jsonl'}")
        return write_results(out, args, complete, kept, planner, robustness, loop, engine, start=None)

    partial = (out / "runs.jsonl").open("w")  # every episode as it finishes (kept if the suite is cut short)
    for record in earlier:
        partial.write(json.dumps(record) + "\n")

    def progress(done, total, r):
        partial.write(json.dumps(r) + "\n")
        partial.flush()
        print(f"  [{done}/{total}] {r['policy']} {r['experiment']} {r['push']} seed {r['seed']} {r['controller']}: "
              f"fell {r['fell']}, lateral {r['lateral_rmse']:.3f} m ({r['wall_time_s']:.0f} s)", flush=True)

    try:
        if args.ray:
            from rgb_warp.cluster import run_suite_ray

            gpus = args.gpus_per_episode if args.gpus_per_episode is not None else float(args.backend == "warp")
            runs = run_suite_ray(cases, planner, args.backend, args.ray_address, gpus, progress=progress,
                                 engine=engine, batch_size=args.batch_size, robustness=robustness, done=done,
                                 loop=loop)
        else:
            deadline = None if args.stop_after is None else start + args.stop_after
            runs = run_suite(cases, planner, args.backend, args.workers, progress, engine, args.batch_size,
                             robustness, done, loop, deadline, args.concurrent_batches)
    finally:
        partial.close()
    runs = kept + runs
    complete = complete_cases(cases, runs) if args.stop_after is not None else cases  # else every cell ran
    if len(complete) < len(cases):
        print(f"stopped after --stop-after {args.stop_after:g} s: {len(runs)} of {2 * len(cases)} episodes; "
              f"--resume --out {out} goes on", flush=True)
        if not complete:
            return 0
        cases = complete
    return write_results(out, args, cases, runs, planner, robustness, loop, engine, start)


def write_results(out: Path, args, cases, runs, planner, robustness, loop, engine: str, start: float | None) -> int:
    """suite.md, suite.json and suite.png of ``cases`` (each complete in ``runs``); ``start``: the run's, for its
    wall time (None: nothing ran)."""
    rows = verdicts(cases, runs)
    table = markdown_table(rows)
    holds = sum(r["holds"] for r in rows)
    wall = "" if start is None else f" ({time.perf_counter() - start:.0f} s wall)"
    summary = f"RGB >= RL in {holds}/{len(rows)} cells; {survival_summary(rows)}{wall}"
    pooled = over_the_stride(rows)
    if pooled:  # the walks pushed at several gait phases: survival over the whole stride as well
        table += ("\n\nOver the stride (the cells above pooled over their gait phases):\n\n" + stride_table(pooled)
                  + "\n\nOver the stride: " + survival_summary(pooled, unit="pushes"))
    print("\n" + table + "\n\n" + summary)
    (out / "suite.md").write_text(table + "\n\n" + summary + "\n")
    (out / "suite.json").write_text(json.dumps({"suite": args.suite, "planner": asdict(planner),
                                                "robustness": asdict(robustness), "loop": asdict(loop),
                                                "backend": args.backend, "engine": engine, "cells": rows,
                                                "over_the_stride": pooled,
                                                "runs": runs}, indent=1,
                                               default=str))
    heat_map(rows, out / "suite.png")
    print(f"results in {out.resolve()}")
    return 0


def select(cases, priors=None, tasks=None, pushes=None):
    """The cases of a slice of the grid; a filter that matches nothing is refused (a typo would run nothing)."""
    for name, wanted, label in (("--priors", priors, lambda c: c.prior), ("--tasks", tasks, lambda c: c.task.name)):
        if wanted:
            unknown = sorted(set(wanted) - {label(c) for c in cases})
            if unknown:
                raise ValueError(f"{name}: {unknown} not in this suite (it has {sorted({label(c) for c in cases})})")
            cases = [c for c in cases if label(c) in wanted]
    if pushes:
        unmatched = [w for w in pushes if not any(c.push.startswith(w) for c in cases)]
        if unmatched:
            raise ValueError(f"--pushes: {unmatched} match no push label of this suite")
        cases = [c for c in cases if any(c.push.startswith(w) for w in pushes)]
    return cases


def with_cost_params(cases, texts):
    """The cases with each 'term.param=value' set in every task that has the term (validated); one that no task
    of the slice has is refused (a typo would change nothing)."""
    for text in texts:
        term, param, value = parse_cost_param(text)
        if not any(term in c.task.costs for c in cases):
            raise ValueError(f"--cost-param {text!r}: no task of this grid has the cost term {term!r}")
        cases = [replace(c, task=c.task.with_param(term, param, value)) if term in c.task.costs else c
                 for c in cases]
    return cases


def earlier_runs(out: Path, settings: dict) -> list[dict]:
    """The episodes of <out>/runs.jsonl (one per episode); refused when the folder's suite ran with other settings
    (its settings.json), since mixing them would make a table of two different controllers."""
    saved = out / "settings.json"
    if not saved.exists() or not (out / "runs.jsonl").exists():
        raise ValueError(f"--resume: {out} has no settings.json and runs.jsonl of an earlier suite")
    earlier = json.loads(saved.read_text())
    now = json.loads(json.dumps(settings, default=str))
    if earlier != now:
        changed = sorted(k for k in now if earlier.get(k) != now[k])
        raise ValueError(f"--resume: {out} ran with other settings ({', '.join(changed)} differ)")
    return list({record_key(r): r for r in read_runs(out / "runs.jsonl")}.values())


def read_runs(path: Path) -> list[dict]:
    """The episode records of a runs.jsonl (one JSON object a line)."""
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


RL_SETTINGS = ("suite", "seeds", "backend", "phases", "cost_params")  # what a pure-RL episode of a grid depends on


def rl_runs(source: Path, settings: dict) -> list[dict]:
    """The pure-RL episodes of the suite folder ``source``; refused when it ran a grid whose RL episodes differ
    (RL never sees the planner's or the robustness settings)."""
    saved = source / "settings.json"
    if not saved.exists():
        raise ValueError(f"--rl-from: {source} has no settings.json of an earlier suite")
    earlier, now = json.loads(saved.read_text()), json.loads(json.dumps(settings, default=str))
    changed = [k for k in RL_SETTINGS if earlier.get(k) != now.get(k)]
    if changed:
        raise ValueError(f"--rl-from: {source} ran another grid ({', '.join(changed)} differ)")
    if (source / "runs.jsonl").exists():
        records = read_runs(source / "runs.jsonl")
    elif (source / "suite.json").exists():
        records = json.loads((source / "suite.json").read_text())["runs"]
    else:
        raise ValueError(f"--rl-from: {source} has neither runs.jsonl nor suite.json")
    return [r for r in records if r["controller"] == "rl"]


if __name__ == "__main__":
    sys.exit(main())
