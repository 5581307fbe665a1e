"""Probe: RGB hands the robot to the prior alone (the task's command, no guidance, no correction) from time T on
('handover=<T>', joined with '+' to probe.py's variants; '+what=plan': only the planner's correction is dropped
from T on (the guidance stays), '+what=guidance': only the guidance (the planner goes on)). Tells whether the
state RGB leaves the robot in at T is what falls, or what RGB does after T:

    SUITE=full python handover_probe.py fastsac lane_change_+0.50 "left 40 N s @ phase 0.50" handover=3.4 --cell
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-17"))
import probe  # noqa: E402  # noqa: F401  (every RecoveryConfig field and memory= as variants)

from rgb_warp.batched import runner  # noqa: E402

HANDOVER = {"t": float("inf"), "what": "both"}  # what is handed over: 'both', 'plan' (the correction), 'guidance'
plain_apply, plain_command = runner._Loop._apply, runner._Loop._command


def apply(self, plan, t, q_rl):
    if t >= HANDOVER["t"] - 1e-9 and HANDOVER["what"] in ("both", "plan"):
        return q_rl.double()
    return plain_apply(self, plan, t, q_rl)


def command(self, k, qpos):
    if k * self.decimation * self.dt >= HANDOVER["t"] - 1e-9 and HANDOVER["what"] in ("both", "guidance"):
        return self.commands[k]
    return plain_command(self, k, qpos)


def main() -> None:
    items = sys.argv[4].split("+")
    for item in items:
        if item.startswith("handover="):
            HANDOVER["t"] = float(item[len("handover="):])
        if item.startswith("what="):
            HANDOVER["what"] = item[len("what="):]
    sys.argv[4] = "+".join(i for i in items if not i.startswith(("handover=", "what="))) or "default"
    print(f"# handover at {HANDOVER['t']} s of: {HANDOVER['what']}")
    probe.diag.plain_apply = apply  # diag's trace wrapper calls this one
    runner._Loop._apply, runner._Loop._command = apply, command
    probe.diag.main()


if __name__ == "__main__":
    main()
