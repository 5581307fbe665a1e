"""A suite folder for an A/B on the pure-RL episodes of an earlier suite: SRC's RL records (its suite.json) into
DST/runs.jsonl and its settings.json with the given robustness settings set (e.g. recovery.foresight=2), so that
`evaluate.py --resume --out DST` with those settings runs only RGB. Usage: python rl_from_suite.py SRC DST
recovery.foresight=2 ..."""
import json
import sys
from pathlib import Path

src, dst = Path(sys.argv[1]), Path(sys.argv[2])
dst.mkdir(parents=True, exist_ok=True)
settings = json.loads((src / "settings.json").read_text())
for change in sys.argv[3:]:
    path, value = change.split("=")
    group, field = path.split(".")
    settings["robustness"][group][field] = float(value)
(dst / "settings.json").write_text(json.dumps(settings, indent=1))
records = [r for r in json.loads((src / "suite.json").read_text())["runs"] if r["controller"] == "rl"]
(dst / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
print(f"{len(records)} RL episodes into {dst}; robustness {settings['robustness']}")
