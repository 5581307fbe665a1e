"""The throughput script runs end to end on this machine and writes what it printed."""
import json

import pytest

pytest.importorskip("mujoco_warp")


@pytest.mark.slow
def test_profile_quick_writes_rows(tmp_path, capsys, load_script):
    script = load_script("profile_throughput")
    out = tmp_path / "t.json"
    assert script.main(["--quick", "--backends", "mujoco", "warp", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert {r["backend"] for r in rows} == {"mujoco", "warp"}
    for r in rows:
        assert r["plan"]["n"] == 5 and r["plan"]["median_ms"] > 0 and r["physics"]["median_ms"] > 0
    assert "| warp | False | 0.02 | 16 |" in capsys.readouterr().out
    assert script.main(["--quick", "--backends", "mujoco", "--prior-in-loop", "--horizons", "0.06",
                           "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert all(r["prior_in_loop"] and r["horizon_steps"] == 30 for r in rows)
    assert "| mujoco | True | 0.06 | 16 |" in capsys.readouterr().out


@pytest.mark.slow
def test_profile_levers_and_unknown_lever(tmp_path, capsys, load_script):
    script = load_script("profile_throughput")
    out = tmp_path / "l.json"
    assert script.main(["--levers", "full", "--samples", "4", "--plans", "2", "--warmup", "1",
                           "--json", str(out)]) == 0
    (row,) = json.loads(out.read_text())["levers"]
    assert row["lever"] == "full" and row["horizon_steps"] == 10 and row["solver_niter_max"] >= 1
    with pytest.raises(SystemExit):
        script.main(["--levers", "no such lever"])
    assert "unknown levers" in capsys.readouterr().err


@pytest.mark.slow
def test_launch_count_sees_the_pruned_kernels():
    from dataclasses import replace

    from rgb_warp.factory import load_setup, planner_options
    from rgb_warp.profiling import count_launches, walking_state

    counts = []
    for prune in (True, False):
        setup = load_setup(planner=replace(planner_options("fast"), prune=prune))
        counts.append(count_launches(setup.planner_model, walking_state(setup)))
    pruned, kept = counts
    assert pruned["per_solver_iteration"] == kept["per_solver_iteration"] > 0
    assert pruned["outside_solver_loop"] < kept["outside_solver_loop"]
    assert pruned["at_cap"] == pruned["outside_solver_loop"] + 4 * pruned["per_solver_iteration"]
    assert "_joint_tendon__locals__kernel" in kept["kernels_at_cap"]
    assert "_joint_tendon__locals__kernel" not in pruned["kernels_at_cap"]
