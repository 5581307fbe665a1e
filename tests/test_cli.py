import json
import subprocess
import sys
from pathlib import Path

import pytest

from rgb_warp.cli import main
from rgb_warp.config import LoopConfig, resolve_loop
from rgb_warp.suite import full
from rgb_warp.tasks import PAPER_UPDATE_RATE_HZ, get_task

ROOT = Path(__file__).resolve().parent.parent


def test_run_warp_rl_prints_metrics_and_writes_json(tmp_path, capsys):
    out = tmp_path / "m.json"
    assert main(["--controller", "rl", "--experiment", "straight_walk", "--duration", "0.5", "--seed", "0", "1",
                 "--json", str(out), "--out", str(tmp_path), "--no-plots"]) == 0
    printed = capsys.readouterr().out
    for label in ("lateral RMSE", "vx RMSE", "heading drift", "mean pelvis height", "fell"):
        assert label in printed
    assert "sigma 0.2 (legs 0.1 while walking, sigma from 1.0 m/s)" in printed  # the run says how its legs sample
    data = json.loads(out.read_text())
    assert len(data["runs"]) == 2 and {r["seed"] for r in data["runs"]} == {0, 1}
    for key in ("fell", "final_x", "final_y", "final_yaw_deg", "lateral_rmse", "vx_rmse", "vy_rmse", "vx_rmse_1s",
                "vy_rmse_1s", "heading_drift_deg", "mean_height"):
        assert key in data["runs"][0]
    assert "straight_walk/rl" in data["summary"]


def test_seeds_run_as_one_batch_with_the_batched_engine(tmp_path):
    """run_warp.py --engine batched: the seeds stepped together give the numbers of the seeds one by one."""
    runs = {}
    for engine in ("batched", "episodes"):
        out = tmp_path / f"{engine}.json"
        assert main(["--compare", "--experiment", "straight_walk", "--backend", "mujoco", "--mode", "sync", "-N", "8",
                     "--duration", "0.2", "--seed", "0", "1", "--engine", engine, "--json", str(out), "--out",
                     str(tmp_path), "--no-plots"]) == 0
        runs[engine] = json.loads(out.read_text())["runs"]
    assert [r.get("engine") for r in runs["batched"]] == ["batched"] * 4
    for a, b in zip(runs["batched"], runs["episodes"]):
        assert (a["controller"], a["seed"]) == (b["controller"], b["seed"])
        assert a["lateral_rmse"] == b["lateral_rmse"] and a["heading_rmse_deg"] == b["heading_rmse_deg"]


def test_compare_rgb_short(tmp_path, capsys):
    out = tmp_path / "c.json"
    assert main(["--compare", "--experiment", "squat", "--backend", "mujoco", "-N", "8", "--duration", "0.1",
                 "--json", str(out), "--out", str(tmp_path), "--no-plots"]) == 0
    summary = json.loads(out.read_text())["summary"]
    assert {"squat/rl", "squat/rgb"} <= set(summary)
    assert "height_rmse" in summary["squat/rgb"] and summary["squat/rgb"]["plans"]["mean"] > 0


def test_an_async_run_says_when_its_planners_update_under_the_paper_rate(tmp_path, capsys):
    out = tmp_path / "a.json"
    assert main(["--controller", "rgb", "--experiment", "squat", "--backend", "mujoco", "--mode", "async", "-N", "128",
                 "--duration", "0.1", "--json", str(out), "--out", str(tmp_path), "--no-plots"]) == 0
    slow = json.loads(out.read_text())["summary"]["squat/rgb"]["update_rate_hz_mean"]["mean"] < PAPER_UPDATE_RATE_HZ
    assert (f"under the paper's {PAPER_UPDATE_RATE_HZ:.0f}" in capsys.readouterr().out) == slow


@pytest.mark.parametrize("args,message", [
    (["--sigma", "0"], "must be > 0"),
    (["--num-samples", "-3"], "must be > 0"),
    (["--horizon", "0.001"], "shorter than one physics step"),
    (["--joints", "left_knee_joint,nope"], "unknown joint names"),
    (["--experiment", "backflip"], "invalid choice"),
    (["--push", "t=3,impulse=30,dir=left,duration=-0.1"], "duration must be > 0"),
    (["--push", "t=3,impulse=30,dir=up"], "direction must be one of"),
    (["--cost-param", "lateral_position.ydes=0.3"], "has no parameter"),
    (["--cost-param", "lateral_position.y_des=2:0.3,1:0"], "strictly increasing"),
    (["--task", "squat", "--cost-param", "heading.yaw_des=0.1"], "has no cost term"),
    (["--cost-param", "heading.saturation=0"], "saturation must be a number > 0"),
    (["--command", "1,0"], "vx,vy,wz"),
    (["--recovery-blend", "1.5"], "must be in [0, 1]"),
    (["--recovery-clip", "-0.1"], "must be >= 0 or inf"),
    (["--walk-leg-sigma", "0"], "must be > 0"),
    (["--recovery-noise-hold", "-1"], "must be >= 0"),
    (["--recovery-spin", "-1"], "must be >= 0 or inf"),
    (["--recovery-foresight", "-1"], "must be >= 0"),
    (["--recovery-foresight", "1", "--mode", "async"], "not built for the asynchronous loop"),
    (["--recovery-foresight", "1", "--prior-in-loop", "--horizon", "0.1"], "not built for the prior-in-the-loop"),
    (["--prior-in-loop"], "at least two policy periods"),
    (["--command-sigma", "0.3"], "needs prior_in_loop"),
    (["--prior-in-loop", "--horizon", "0.1", "--planner-dt", "0.003"], "divides the policy period"),
    (["--engine", "batched", "--mode", "async"], "batched engine is synchronous"),
    (["--engine", "batched", "--prior-in-loop", "--horizon", "0.1"], "does not run the prior-in-the-loop"),
])
def test_invalid_options_refused_before_running(args, message):
    result = subprocess.run([sys.executable, str(ROOT / "scripts" / "run_warp.py"), *args],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    assert message in result.stderr


def test_wrong_policy_file_is_refused(tmp_path):
    bad = tmp_path / "policy.onnx"
    bad.write_bytes(b"garbage")
    result = subprocess.run([sys.executable, str(ROOT / "scripts" / "run_warp.py"), "--policy", str(bad)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "not a readable ONNX file" in result.stderr


def test_quick_smoke_run_writes_results_and_plots(tmp_path):
    """The main job end to end in its CI-sized form: both experiments, RL vs RGB, JSON and PNGs."""
    result = subprocess.run([sys.executable, str(ROOT / "scripts" / "run_warp.py"), "--quick", "--out", str(tmp_path)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "== straight_walk ==" in result.stdout and "== squat ==" in result.stdout
    data = json.loads((tmp_path / "results.json").read_text())
    assert {"straight_walk/rl", "straight_walk/rgb", "squat/rl", "squat/rgb"} <= set(data["summary"])
    for name in ("straight_walk.png", "squat.png"):
        png = tmp_path / name
        assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_planner_threads_auto_is_one_off_the_gpu():
    assert resolve_loop(LoopConfig(mode="async"), "mujoco").planner_threads == 1
    assert resolve_loop(LoopConfig(mode="sync"), "warp").planner_threads == 1
    assert resolve_loop(LoopConfig(mode="async", planner_threads=3), "mujoco").planner_threads == 3


def _evaluate(*args, suite="smoke"):
    return subprocess.run([sys.executable, str(ROOT / "scripts" / "evaluate.py"), "--suite", suite, *args],
                          capture_output=True, text=True, timeout=600)


def test_suite_slices_are_checked_before_anything_runs(tmp_path):
    """--tasks / --pushes select a slice of a grid; a name that matches nothing is an error, not an empty run."""
    typo = _evaluate("--tasks", "trun_+0.50", "--out", str(tmp_path), suite="full")
    assert typo.returncode == 2 and "['trun_+0.50'] not in this suite" in typo.stderr and "turn_+0.50" in typo.stderr
    nothing = _evaluate("--pushes", "up", "--out", str(tmp_path), suite="full")
    assert nothing.returncode == 2 and "--pushes: ['up'] match no push label" in nothing.stderr
    elsewhere = _evaluate("--phases", "4", "--out", str(tmp_path), suite="robust")
    assert elsewhere.returncode == 2 and "--phases: only the full suite" in elsewhere.stderr
    too_fine = _evaluate("--phases", "51", "--out", str(tmp_path), suite="full")
    assert too_fine.returncode == 2 and "phases must be 1 to 50 (the policy steps of a gait period)" in too_fine.stderr
    apart = _evaluate("--concurrent-batches", "2", "--engine", "episodes", "--out", str(tmp_path))
    assert apart.returncode == 2 and "--concurrent-batches: only the batched engine" in apart.stderr
    assert not (tmp_path / "runs.jsonl").exists()


def test_suite_cost_params_set_every_task_that_has_the_term(tmp_path, load_script):
    """--cost-param sets a parameter in every task of the slice with that term (the others keep theirs); a term no
    task has, or a bad value, is refused before anything runs."""
    evaluate = load_script("evaluate")
    cases = evaluate.with_cost_params(full(1), ["lateral_position.saturation=0.2"])
    lanes = [c for c in cases if "lateral_position" in c.task.costs]
    assert lanes and all(c.task.param("lateral_position", "saturation") == 0.2 for c in lanes)
    assert all(c.task.costs == get_task("squat").costs for c in cases if c.task.name == "squat")
    absent = _evaluate("--tasks", "squat", "--cost-param", "lateral_position.saturation=0.2", "--out",
                       str(tmp_path), suite="full")
    assert absent.returncode == 2 and "no task of this grid has the cost term 'lateral_position'" in absent.stderr
    bad = _evaluate("--cost-param", "lateral_position.saturation=-1", "--out", str(tmp_path), suite="full")
    assert bad.returncode == 2 and "saturation must be a number > 0" in bad.stderr
    assert not (tmp_path / "runs.jsonl").exists()


def test_suite_resumes_a_run_cut_short_and_refuses_other_settings(tmp_path):
    """--resume keeps the episodes a folder has and runs only the missing ones; other settings are refused."""
    first = _evaluate("-N", "8", "--out", str(tmp_path))
    assert first.returncode == 0, first.stderr[-2000:]
    table = (tmp_path / "suite.md").read_text()
    lines = (tmp_path / "runs.jsonl").read_text().splitlines()
    assert len(lines) == 2  # the smoke case, RL and RGB
    (tmp_path / "runs.jsonl").write_text(lines[0] + "\n")  # as if cut short after pure RL's episode
    resumed = _evaluate("-N", "8", "--out", str(tmp_path), "--resume")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "resumed: 1 episodes kept" in resumed.stdout and resumed.stdout.count("  [1/1] ") == 1
    assert " rgb: " in resumed.stdout and " rl: " not in resumed.stdout  # only the missing episode ran
    assert (tmp_path / "suite.md").read_text().split("\n\n")[0] == table.split("\n\n")[0]  # the same cells
    assert len((tmp_path / "runs.jsonl").read_text().splitlines()) == 2
    other = _evaluate("-N", "16", "--out", str(tmp_path), "--resume")
    assert other.returncode == 2 and "ran with other settings (planner differ)" in other.stderr
    nowhere = _evaluate("--resume")
    assert nowhere.returncode == 2 and "--resume needs --out" in nowhere.stderr


def test_suite_stops_after_its_time_between_batches_and_resumes(tmp_path):
    """--stop-after: no batch starts after the time (the first always runs); the cells not complete are left out of
    the table and --resume runs the rest; --report writes the table of the complete cells and runs nothing."""
    stopped = _evaluate("-N", "8", "--stop-after", "0", "--out", str(tmp_path))
    assert stopped.returncode == 0, stopped.stderr[-2000:]
    assert "stopped after --stop-after 0 s: 1 of 2 episodes" in stopped.stdout and " rgb: " not in stopped.stdout
    assert len((tmp_path / "runs.jsonl").read_text().splitlines()) == 1  # pure RL's batch ran first
    assert not (tmp_path / "suite.md").exists()  # its only cell is not complete
    nothing = _evaluate("-N", "8", "--report", "--out", str(tmp_path))
    assert nothing.returncode == 2 and "--report: no cell of this grid is complete" in nothing.stderr
    resumed = _evaluate("-N", "8", "--stop-after", "0", "--out", str(tmp_path), "--resume")
    assert resumed.returncode == 0 and "stopped" not in resumed.stdout and " rgb: " in resumed.stdout
    assert (tmp_path / "suite.md").exists()
    runs, table = (tmp_path / "runs.jsonl").read_text(), (tmp_path / "suite.md").read_text()
    (tmp_path / "suite.md").unlink()
    report = _evaluate("-N", "8", "--report", "--out", str(tmp_path))  # writes the table again, runs nothing
    assert report.returncode == 0 and "--report: 1 of 1 cases complete" in report.stdout, report.stderr[-2000:]
    assert " rl: " not in report.stdout and " rgb: " not in report.stdout
    assert (tmp_path / "runs.jsonl").read_text() == runs
    assert (tmp_path / "suite.md").read_text().split("\n\n")[0] == table.split("\n\n")[0]
    workers = _evaluate("--stop-after", "60", "--workers", "2", "--out", str(tmp_path))
    assert workers.returncode == 2 and "--stop-after: only a run of one batch or episode at a time" in workers.stderr


def test_suite_takes_pure_rl_from_an_earlier_folder_and_refuses_another_grid(tmp_path):
    """--rl-from: an A/B of an RGB setting on the same RL episodes (only RGB runs); another grid is refused."""
    first = _evaluate("-N", "8", "--out", str(tmp_path / "a"))
    assert first.returncode == 0, first.stderr[-2000:]
    (tmp_path / "a" / "runs.jsonl").unlink()  # a committed folder keeps only suite.json
    other = _evaluate("-N", "8", "--recovery-blend", "1", "--rl-from", str(tmp_path / "a"),
                      "--out", str(tmp_path / "b"))
    assert other.returncode == 0, other.stderr[-2000:]
    assert "pure RL: 1 episodes kept" in other.stdout and " rl: " not in other.stdout and " rgb: " in other.stdout
    rl = lambda folder: [r for r in json.loads((folder / "suite.json").read_text())["runs"] if r["controller"] == "rl"]
    assert rl(tmp_path / "b") == rl(tmp_path / "a")
    wrong = _evaluate("--backend", "warp", "--rl-from", str(tmp_path / "a"), "--out", str(tmp_path / "c"))
    assert wrong.returncode == 2 and "ran another grid (backend differ)" in wrong.stderr
    empty = _evaluate("--rl-from", str(tmp_path / "c"), "--out", str(tmp_path / "d"))
    assert empty.returncode == 2 and "has no settings.json" in empty.stderr


def test_suite_simulates_a_plan_delay_episode_by_episode(tmp_path):
    """--plan-delay runs the suite as async planners would act (episodes engine, compensated by default), records
    the delay with each RGB episode, and is refused by the batched engine and by a resume at another delay."""
    run = _evaluate("-N", "8", "--plan-delay", "0.004", "--out", str(tmp_path))
    assert run.returncode == 0, run.stderr[-2000:]
    suite = json.loads((tmp_path / "suite.json").read_text())
    assert suite["engine"] == "episodes" and suite["loop"]["plan_delay"] == 0.004
    rgb = next(r for r in suite["runs"] if r["controller"] == "rgb")
    assert rgb["plan_delay_ms"] == 4.0 and rgb["delay_compensated"] is True
    other = _evaluate("-N", "8", "--plan-delay", "0.006", "--out", str(tmp_path), "--resume")
    assert other.returncode == 2 and "ran with other settings (loop differ)" in other.stderr
    batched = _evaluate("--engine", "batched", "--plan-delay", "0.004", "--out", str(tmp_path))
    assert batched.returncode == 2 and "a --plan-delay runs episode by episode" in batched.stderr
