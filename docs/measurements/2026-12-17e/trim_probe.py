"""gd_probe.py (every probe variant) plus an integral trim on the guidance: TRIM=<ki> [1/s^2] adds to the
guidance's world-frame lateral speed a trim that integrates -ki x (y - line) at every policy step while the pelvis
is within TRIM_BAND [m] (default 0.2) of its line and the recovery gate is closed, at most TRIM_MAX [m/s] (default
0.2): a prior that drifts steadily (PPO) is commanded the lateral velocity that cancels its drift.
SIGMA_LEGS=<rad> / SIGMA_UPPER=<rad>: the legs' / the other joints' sigma (each defaults to the planner's).
BOOST=<rad>,<T>: the legs' sigma is <rad> from a gate opening until T s after the gate closes.

    TRIM=1 SUITE=robust python trim_probe.py ppo straight_walk none default 0,1,2,3,4 --cell
"""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-17d"))
import gd_probe  # noqa: E402
import torch  # noqa: E402

from rgb_warp.batched import runner  # noqa: E402
from rgb_warp.costs import beyond_deadband  # noqa: E402
from rgb_warp.geometry import heading_cos_sin  # noqa: E402

KI = float(os.environ.get("TRIM", "0"))
BAND = float(os.environ.get("TRIM_BAND", "0.2"))
MAX = float(os.environ.get("TRIM_MAX", "0.2"))
POLICY_DT = 0.02
TRIMS = []


def command_trimmed(self, k, qpos):
    if self.guidance is None:
        return self.commands[k]
    config, lines, limits = self.guidance
    qpos = qpos.to(self.device, torch.float64)
    error = qpos[:, 1] - lines[k]
    if k == 0 or not hasattr(self, "trim"):
        self.trim = torch.zeros_like(error)
    gate_closed = torch.ones_like(error, dtype=torch.bool)
    if self.gate.until is not None:
        gate_closed = (k * self.decimation * self.dt > self.gate.until.to(self.device) + 1e-9)
    integrate = (error.abs() < BAND) & gate_closed
    self.trim = torch.where(integrate, self.trim - KI * error * POLICY_DT, self.trim).clamp(-MAX, MAX)
    speed = (-config.gain * beyond_deadband(error, config.deadband) + self.trim).clamp(-config.max_speed,
                                                                                      config.max_speed)
    cos, sin = heading_cos_sin(qpos)
    offset = torch.stack([sin * speed, cos * speed, torch.zeros_like(speed)], dim=-1)
    command = self.commands[k]
    low, high = (x.to(command.device) for x in limits)
    offset = torch.minimum(torch.maximum(offset, (low - command).clamp(max=0)), (high - command).clamp(min=0))
    if k % 50 == 0:
        TRIMS.append(self.trim.clone())
    return command + offset


if KI > 0:
    runner._Loop._command = command_trimmed
    print(f"# guidance trim: ki {KI} 1/s^2 within {BAND} m, at most {MAX} m/s")
SIGMA_LEGS, SIGMA_UPPER = os.environ.get("SIGMA_LEGS"), os.environ.get("SIGMA_UPPER")
if SIGMA_LEGS or SIGMA_UPPER:  # per-joint sigma: the legs' and the rest's (default: the planner's sigma)
    from dataclasses import replace

    from rgb_warp.factory import load_setup
    from rgb_warp.mppi import LEG_JOINT_WORDS
    names = load_setup("fastsac").info.joint_names
    plain_settings = gd_probe.probe.diag.settings

    def settings_with_sigmas(variant):
        kind, rob, planner = plain_settings(variant)
        legs, upper = (float(x) if x else planner.sigma for x in (SIGMA_LEGS, SIGMA_UPPER))
        sigma = tuple(legs if any(w in n for w in LEG_JOINT_WORDS) else upper for n in names)
        return kind, rob, replace(planner, sigma=sigma)

    gd_probe.probe.diag.settings = settings_with_sigmas
    print(f"# sigma legs {SIGMA_LEGS}, the rest {SIGMA_UPPER}")
if "BOOST" in os.environ:  # BOOST=<sigma>,<T>: the legs' sigma is <sigma> from a gate opening to T s after it closes
    from rgb_warp.mppi import LEG_JOINT_WORDS as WORDS
    BOOST_SIGMA, BOOST_T = (float(x) for x in os.environ["BOOST"].split(","))
    plain_plan = runner._Loop._plan
    leg_mask = None

    def plan_boosted(self, t, q_rl, generation, command, latest):
        global leg_mask
        sampler = self.planner.sampler
        if not hasattr(self, "base_sigma"):
            self.base_sigma = sampler.sigma.clone()
            names = gd_probe.probe.diag.load_setup("fastsac").info.joint_names
            leg_mask = torch.tensor([any(w in n for w in WORDS) for n in names])
        boosted = torch.where(leg_mask, torch.full_like(self.base_sigma, BOOST_SIGMA), self.base_sigma)
        after = (t <= self.gate.until.to(self.device) + BOOST_T + 1e-9) if self.gate.until is not None else \
            torch.zeros(self.E, dtype=torch.bool)
        sampler.sigma = torch.where(after[:, None], boosted, self.base_sigma)[:, None, None, :]
        return plain_plan(self, t, q_rl, generation, command, latest)

    runner._Loop._plan = plan_boosted
    print(f"# the legs' sigma {BOOST_SIGMA} from a gate opening to {BOOST_T} s after it closes")
if __name__ == "__main__":
    gd_probe.probe.diag.main()
    if TRIMS:
        print("# trim every 1 s (the last batch):", [round(x.mean().item(), 3) for x in TRIMS[-8:]])
