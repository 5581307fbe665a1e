"""Two suite runs side by side (rgb_warp.suite_compare, scripts/compare_suites.py)."""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from rgb_warp.suite_compare import compare, comparison_text, load_cells

ROOT = Path(__file__).resolve().parents[1]


def cell(task, push, rl, rgb, rl_tracking, rgb_tracking, holds, episodes=5):
    return {"prior": "ppo", "task": task, "push": push, "metric": "lateral_rmse", "episodes": episodes,
            "rl_survived": rl, "rgb_survived": rgb, "rl_tracking": rl_tracking, "rgb_tracking": rgb_tracking,
            "holds": holds}


BASE = [cell("walk", "none", 5, 5, 0.2, 0.06, True), cell("walk", "left 40", 3, 5, 0.3, 0.2, True),
        cell("lane", "left 40", 4, 2, 0.4, 0.3, False), cell("only_in_base", "none", 5, 5, 0.1, 0.05, True)]
NEW = [cell("walk", "none", 5, 5, 0.2, 0.06, True), cell("walk", "left 40", 4, 3, 0.3, 0.25, False),
       cell("lane", "left 40", 4, 5, 0.4, 0.3, True)]


def test_changed_verdicts_and_survival_summed_per_push_over_the_common_cells():
    result = compare(BASE, NEW)
    assert result["cells"] == 3 and result["holds"] == (2, 2)
    assert [(b["task"], b["holds"], n["holds"]) for b, n in result["changed"]] == [("walk", True, False),
                                                                                  ("lane", False, True)]
    assert result["per_push"]["left 40"] == {"episodes": 10, "base": [7, 7], "new": [8, 8]}
    assert result["total"] == {"episodes": 15, "base": [12, 12], "new": [13, 13]}
    text = comparison_text(result)
    assert "| ppo | walk | left 40 | 3/5 5/5, 0.3 0.2 (holds) | 4/5 3/5, 0.3 0.25 (fails) |" in text
    assert "| all | 15 | 12 | 12 | 13 | 13 |" in text


def test_a_cell_where_no_episode_survived_prints_nan_tracking():
    result = compare([cell("walk", "right 40", 0, 1, math.nan, 0.3, True)],
                     [cell("walk", "right 40", 1, 0, 0.5, math.nan, False)])
    assert "0/5 1/5, nan 0.3 (holds) | 1/5 0/5, 0.5 nan (fails)" in comparison_text(result)


def test_runs_without_common_cells_or_with_other_seeds_are_refused():
    with pytest.raises(ValueError, match="no cell in common"):
        compare(BASE[:1], [cell("stand", "none", 5, 5, 0.01, 0.005, True)])
    with pytest.raises(ValueError, match="5 episodes in one run, 16 in the other"):
        compare(BASE[:1], [cell("walk", "none", 16, 16, 0.2, 0.06, True, episodes=16)])


def test_script_reads_two_suite_folders_and_refuses_a_file_that_is_no_suite(tmp_path):
    for name, cells in (("base", BASE), ("new", NEW)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "suite.json").write_text(json.dumps({"suite": "robust", "cells": cells}))
    out = tmp_path / "comparison.md"
    run = subprocess.run([sys.executable, str(ROOT / "scripts" / "compare_suites.py"), str(tmp_path / "base"),
                          str(tmp_path / "new" / "suite.json"), "--out", str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "holding: base 2, new 2" in run.stdout and out.read_text().strip() == run.stdout.strip()
    refused = subprocess.run([sys.executable, str(ROOT / "scripts" / "compare_suites.py"), str(tmp_path / "base"),
                              str(tmp_path)], capture_output=True, text=True)
    assert refused.returncode == 2 and "no suite results at" in refused.stderr
    (tmp_path / "settings.json").write_text(json.dumps({"suite": "robust"}))
    with pytest.raises(ValueError, match="has no 'cells'"):
        load_cells(tmp_path / "settings.json")
    with pytest.raises(FileNotFoundError, match="no suite results"):
        load_cells(tmp_path / "missing")
