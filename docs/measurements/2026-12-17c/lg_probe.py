"""probe.py (trace or --cell) with the lane tasks' line guidance changed: LG=deadband,lookahead (the heading
term's, in lane_change tasks built by the suite after this is set):

    LG=0.1,0.5 SUITE=robust python lg_probe.py fastsac lane_change_+0.30 "left 30" default 0 1.5 6 0.25
"""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-17"))
import probe  # noqa: E402

from rgb_warp import tasks  # noqa: E402

if "LG" in os.environ:
    deadband, lookahead = (float(v) for v in os.environ["LG"].split(","))
    tasks.LINE_GUIDANCE.update(deadband=deadband, lookahead=lookahead)
    print(f"# line guidance of lanes: deadband {deadband} m, lookahead {lookahead} m")
if __name__ == "__main__":
    probe.diag.main()
