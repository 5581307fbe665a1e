"""Probe guidance variants. Capture-point guidance: the guidance steers y + T * vy (the pelvis' world-frame
lateral velocity) to the line instead of y, so a push is answered at once. A variant 'cp=<T>' (joined with '+' to
diag.py's variants):

    SUITE=robust python cp_probe.py ppo straight_walk left cp=0.3

'offrec': no guidance while the recovery gate is open (the prior gets the task's command, as pure RL does).
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-15h"))
import diag  # noqa: E402

from rgb_warp.batched import runner  # noqa: E402
from rgb_warp.guidance import guided_commands  # noqa: E402

LOOKAHEAD = {"T": 0.0, "off_while_recovering": False}


def command_with_velocity(self, k, qpos):
    if self.guidance is None:
        return self.commands[k]
    config, lines, limits = self.guidance
    ahead = qpos.to(self.device, torch.float64).clone()
    ahead[:, 1] += LOOKAHEAD["T"] * self.worlds.qvel[:, 1].to(self.device, torch.float64)
    guided = guided_commands(config, self.commands[k], ahead, lines[k], limits)
    if LOOKAHEAD["off_while_recovering"] and self.gate.until is not None:  # the gate as of the last step
        t = k * self.decimation * self.dt
        recovering = (t <= self.gate.until + 1e-9).to(self.device)
        guided = torch.where(recovering[:, None], self.commands[k], guided)
    return guided


import torch  # noqa: E402


def main() -> None:
    items = sys.argv[4].split("+")
    for item in items:
        if item.startswith("cp="):
            LOOKAHEAD["T"] = float(item[3:])
        if item == "offrec":
            LOOKAHEAD["off_while_recovering"] = True
    sys.argv[4] = "+".join(i for i in items if not i.startswith("cp=") and i != "offrec") or "default"
    runner._Loop._command = command_with_velocity
    label = f"cp={LOOKAHEAD['T']} guidance off while recovering: {LOOKAHEAD['off_while_recovering']}"
    print("#", label)
    sys.argv.append("--cell")
    diag.main()


if __name__ == "__main__":
    main()
