"""The forecast benchmark runs end to end on this machine (plain MuJoCo worlds on a CPU) and writes what it printed."""
import json

import pytest


@pytest.mark.slow
def test_benchmark_foresight_times_both_models(tmp_path, capsys, load_script):
    out = tmp_path / "f.json"
    script = load_script("benchmark_foresight")
    assert script.main(["--sizes", "1", "2", "--seconds", "0.04", "--repeats", "1", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [r["episodes"] for r in rows] == [1, 2] and [r["forecast_worlds"] for r in rows] == [2, 4]
    for r in rows:
        assert r["world_step_s"] > 0
        for which, steps in (("world", 20), ("planner", 8)):  # 0.04 s at the world's 0.002 s, the planner's 0.005 s
            assert r[f"forecast_{which}_steps"] == steps and r[f"forecast_{which}_s"] > 0
    assert "| 2 | 4 |" in capsys.readouterr().out
