"""The throughput script runs end to end on this machine and writes what it printed."""
import importlib.util
import json
from pathlib import Path

import pytest

pytest.importorskip("mujoco_warp")
SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "profile_throughput.py"


def _script():
    spec = importlib.util.spec_from_file_location("profile_throughput", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_profile_quick_writes_rows(tmp_path, capsys):
    out = tmp_path / "t.json"
    assert _script().main(["--quick", "--backends", "mujoco", "warp", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert {r["backend"] for r in rows} == {"mujoco", "warp"}
    for r in rows:
        assert r["plan"]["n"] == 5 and r["plan"]["median_ms"] > 0 and r["physics"]["median_ms"] > 0
    assert "| warp | 16 |" in capsys.readouterr().out


@pytest.mark.slow
def test_profile_levers_and_unknown_lever(tmp_path, capsys):
    out = tmp_path / "l.json"
    assert _script().main(["--levers", "full", "--samples", "4", "--plans", "2", "--warmup", "1",
                           "--json", str(out)]) == 0
    (row,) = json.loads(out.read_text())["levers"]
    assert row["lever"] == "full" and row["horizon_steps"] == 10 and row["solver_niter_max"] >= 1
    with pytest.raises(SystemExit):
        _script().main(["--levers", "no such lever"])
    assert "unknown levers" in capsys.readouterr().err
