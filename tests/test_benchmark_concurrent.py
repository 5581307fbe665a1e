"""The concurrent-batches benchmark runs end to end on this machine (plain MuJoCo on a CPU) and writes what it
printed."""
import json

import pytest


@pytest.mark.slow
def test_benchmark_concurrent_times_batches_alone_and_at_once(tmp_path, capsys, load_script):
    out = tmp_path / "c.json"
    script = load_script("benchmark_concurrent")
    assert script.main(["--episodes", "1", "--duration", "0.1", "--samples", "8", "--foresight", "0.04",
                        "--push-at", "0.02", "--at-once", "2", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [r["at_once"] for r in rows] == [1, 2] and [len(r["falls"]) for r in rows] == [1, 2]
    assert rows[1]["one_at_a_time_s"] == pytest.approx(2 * rows[0]["wall_s"]) and rows[1]["wall_s"] > 0
    assert "| 2 | " in capsys.readouterr().out
