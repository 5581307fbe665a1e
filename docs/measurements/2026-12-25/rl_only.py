"""A suite folder for an A/B on the same pure-RL episodes: copies SRC's RL records into DST/runs.jsonl and its
settings.json with the given robustness settings changed (e.g. recovery.spin=inf), so that `evaluate.py --resume
--out DST` with those settings runs only RGB. Usage: python rl_only.py SRC DST recovery.spin=inf ..."""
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
records = [line for line in (src / "runs.jsonl").read_text().splitlines()
           if line.strip() and json.loads(line)["controller"] == "rl"]
(dst / "runs.jsonl").write_text("\n".join(records) + "\n")
print(f"{len(records)} RL episodes into {dst}; robustness {settings['robustness']}")
