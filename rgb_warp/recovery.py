"""The planner yields to the prior while the robot recovers from a disturbance (the robustness rule "RGB is never
worse than its prior").

A push (or a stumble) shows as an abrupt change of the pelvis' horizontal velocity: it leaves its recent average by
far more than an undisturbed gait does (measured, both priors, walks at 0.5 and 1 m/s, standing, squat, lane
changes: under 0.7 m/s; pushes of 20-60 N s on the walk: 0.97-2.5 m/s). A 20 ms planner cannot see where its
correction leads then, and measured, its full correction is what tips the robot over (60 N s to the left: RGB at
the paper's settings tilted 49 deg and fell, the prior alone 8 deg and walked on). So while the velocity is that
far off, and for ``hold`` seconds after, the world executes the prior's target, plus ``blend`` of the planner's
correction where a push from behind opened the gate (``blend_on`` 'forward'; 'all': every opening); the planner
keeps planning and takes over fully again. Why: after a forward push at mid-stride the prior alone spins about its
vertical axis (FastSAC walk, 40 N s: pure RL's yaw -3 to -35 deg in 0.1 s), and handing the robot to it made RGB
fall more often than the prior alone (4 of 5 vs 1); with half the correction the heading holds and all 5 walk on.
Over the full grid's forward 40 N s cells half the correction kept RGB up more often (cells where RGB survives less
often than the prior: 3 of 38 vs 8), but after lateral pushes it cost tracking (a 30 N s push to the left: 0.49 vs
0.21 m lateral RMSE), so only a jump from behind keeps it. The jump that opens the gate sets its blend until the gate
closes: the sideways veer that follows a push from behind does not take it away. ``clip`` bounds each joint's kept
correction (off by default: the whole correction bounded to 0.1 rad instead of half of it survived as often over
the forward 40 N s cells, 200 vs 198 of 220 episodes, and lost the heading of FastSAC's turns, 13.7 vs 1.45 deg).
``axis`` picks the part of the jump that opens the gate, in the pelvis' heading frame.

A push from behind can also start a spin (PPO's turns pushed 40 N s at phase 0.625: the yaw rate swings by 2-7 rad/s
and pure RL and RGB with half the correction stagger and often fall); there the planner's whole correction is what
damps it. ``spin`` (off by default) keeps the whole correction until the gate closes where, within ``spin_window`` s
of a push from behind opening the gate, the pelvis' yaw rate (its 20 ms average; the raw one jumps at every foot
strike) leaves its running average by more than ``spin`` rad/s (undisturbed: under 0.5 on turns, about 1 in lane
changes); it acts on every gate a push from behind opened, whatever ``blend`` (blend 0: the prior alone unless it
spins). Measured at 1 rad/s over the stride (PPO, 40 N s from behind, 8 phases, 16 seeds) it mends the turn
(107 -> 115 of 128, pure RL 116) and fells the straight walk (122 -> 117, RL 122) and the lane +0.3 m (121 -> 113):
not a default.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from rgb_warp.geometry import heading_cos_sin
from rgb_warp.options import fraction, nonnegative, nonnegative_or_inf, option, positive
from rgb_warp.prior import POLICY_DT

AXES = ("all", "lateral", "no-forward")
BLEND_ON = ("all", "forward")
SPIN_FILTER = 0.02  # [s] the yaw rate's average the spin is measured on: the raw one jumps at every foot strike
FORESIGHT_MODELS = ("world", "planner")
FORESIGHT_SHIELDS = ("step", "window")
AUTO_FORESIGHT = 2.0  # [s] falls after a push from behind came 2-2.8 s after it, the plans' forecasts fell ~1 s ahead


def _foresight(text: str) -> float | str:
    """argparse type: 'auto' or a finite number >= 0."""
    return "auto" if text == "auto" else nonnegative(text)


@dataclass(frozen=True)
class RecoveryConfig:
    speed: float = option(0.9, flags=("--recovery-speed",), parse=nonnegative,
                          help="[m/s] the planner yields to the prior while the pelvis' horizontal velocity is this "
                               "far from its recent average (a push); 0: never")
    hold: float = option(0.5, flags=("--recovery-hold",), parse=nonnegative,
                         help="[s] and for this long after")
    time_constant: float = option(0.5, flags=("--recovery-average",), parse=positive(float),
                                  help="[s] time constant of the velocity's running average")
    axis: str = option("all", flags=("--recovery-axis",), choices=AXES,
                       help="the velocity jump measured: 'all' horizontal directions; 'lateral': only along the "
                            "pelvis' left-right axis; 'no-forward': all but a forward jump (a push from behind)")
    blend: float = option(0.5, flags=("--recovery-blend",), parse=fraction,
                          help="the share of the planner's correction the world keeps while recovering (0: the "
                               "prior alone; 1 with no --recovery-clip: no gate)")
    blend_on: str = option("forward", flags=("--recovery-blend-on",), choices=BLEND_ON,
                           help="which openings of the gate keep the blend: 'all', or only those a forward jump opened "
                                "(a push from behind; the others: the prior alone)")
    clip: float = option(math.inf, flags=("--recovery-clip",), parse=nonnegative_or_inf,
                         help="[rad] while recovering, each joint's kept correction (blend x the planner's) is at "
                              "most this; inf: no bound")
    noise_hold: float = option(3.0, flags=("--recovery-noise-hold",), parse=nonnegative,
                               help="[s] from a push until this long after the gate closes the walking legs' "
                                    "noise is sigma, not --walk-leg-sigma (the planner's authority to bring the "
                                    "robot back)")
    spin: float = option(math.inf, flags=("--recovery-spin",), parse=nonnegative_or_inf,
                         help="[rad/s] where a push from behind opened the gate and within --recovery-spin-window s "
                              "the pelvis' yaw rate leaves its running average by this much (a spin), the world "
                              "keeps the planner's whole correction until the gate closes; inf: never")
    spin_window: float = option(0.2, flags=("--recovery-spin-window",), parse=nonnegative,
                                help="[s] how soon after the gate opened a spin counts")
    foresight: float | str = option("auto", flags=("--recovery-foresight",), parse=_foresight,
                                    help="[s] while the robot recovers from a push, forecast this far ahead on the "
                                         "forecast model at the policy steps (below): the prior alone where the plan's "
                                         "forecast falls and the prior's does not, the whole correction while the "
                                         "gate is open where the prior's falls (rgb_warp.foresight; sync mode); 0: "
                                         f"off; auto: {AUTO_FORESIGHT} s in sync mode, off in async mode and with "
                                         "the prior in the loop")
    foresight_every: int = option(1, flags=("--recovery-foresight-every",), parse=positive(int),
                                  help="forecast at every this many policy steps of the episode's clock (a decision "
                                       "holds until the next; all episodes of a batch forecast together)")
    foresight_shield: str = option("step", flags=("--recovery-foresight-shield",), choices=FORESIGHT_SHIELDS,
                                   help="how long the prior alone holds where the plan's forecast fell and the "
                                        "prior's did not: 'step', until the next forecast; 'window', while the gate "
                                        "stays open (no forecasts meanwhile), then per step")
    foresight_model: str = option("world", flags=("--recovery-foresight-model",), choices=FORESIGHT_MODELS,
                                  help="the model the forecasts step: the world's (simulation only: a robot's "
                                       "controller has no exact model of it) or the planner's (at its own "
                                       "timestep, which must divide the policy period)")

    def __post_init__(self):
        if self.foresight != "auto" and not (isinstance(self.foresight, (int, float)) and math.isfinite(self.foresight)
                                             and self.foresight >= 0):
            raise ValueError(f"recovery foresight must be 'auto' or a finite number >= 0 [s], got {self.foresight!r}")
        if not all(math.isfinite(v) and v >= 0 for v in (self.speed, self.hold, self.noise_hold)) \
                or not self.time_constant > 0:
            raise ValueError(f"recovery speed, hold and noise hold must be >= 0 and its time constant > 0, got {self}")
        if not (self.spin >= 0 and math.isfinite(self.spin_window) and self.spin_window >= 0):
            raise ValueError(f"recovery spin must be >= 0 (inf: off) and its window >= 0, got {self.spin}, "
                             f"{self.spin_window}")
        if not self.clip >= 0:
            raise ValueError(f"recovery clip must be >= 0 (inf: no bound), got {self.clip}")
        if not 0 <= self.blend <= 1:
            raise ValueError(f"recovery blend must be in [0, 1], got {self.blend}")
        if self.axis not in AXES:
            raise ValueError(f"unknown recovery axis {self.axis!r}; choose from {AXES}")
        if not (isinstance(self.foresight_every, int) and self.foresight_every >= 1):
            raise ValueError(f"recovery foresight_every must be an integer >= 1 (policy steps), got "
                             f"{self.foresight_every!r}")
        if self.foresight_model not in FORESIGHT_MODELS:
            raise ValueError(f"unknown recovery foresight model {self.foresight_model!r}; choose from "
                             f"{FORESIGHT_MODELS}")
        if self.foresight_shield not in FORESIGHT_SHIELDS:
            raise ValueError(f"unknown recovery foresight shield {self.foresight_shield!r}; choose from "
                             f"{FORESIGHT_SHIELDS}")
        if self.blend_on not in BLEND_ON:
            raise ValueError(f"unknown recovery blend_on {self.blend_on!r}; choose from {BLEND_ON}")

    def forecasts_at(self, t: float) -> bool:
        """Whether the policy step at ``t`` is one the forecasts run at (every ``foresight_every``-th)."""
        return round(t / POLICY_DT) % self.foresight_every == 0

    def shield_end(self, t: float, recovering=False):
        """Until when a shield decided at the policy step ``t`` holds: the next step that forecasts; with the
        'window' shield, where the gate is open (``recovering``: a bool, or an [E] tensor), inf: until it closes."""
        end = t + self.foresight_every * POLICY_DT - 1e-9
        if self.foresight_shield != "window":
            return end
        if isinstance(recovering, torch.Tensor):
            return torch.where(recovering, math.inf, end).double()
        return math.inf if recovering else end

    def foresight_seconds(self, mode: str, prior_in_loop: bool = False) -> float:
        """How far the forecasts look in a loop of ``mode`` (0: none); refuses foresight where it is not built: an
        asynchronous loop (its forecasts take ~0.1 s of CPU per policy step, which a real-time world cannot wait
        for) and the prior-in-the-loop mode (whose world prior follows the plans' command offsets)."""
        if self.foresight == "auto":
            return AUTO_FORESIGHT if mode == "sync" and not prior_in_loop else 0.0
        if self.foresight > 0 and (mode != "sync" or prior_in_loop):
            where = "the prior-in-the-loop mode" if prior_in_loop else "the asynchronous loop"
            raise ValueError(f"recovery foresight ({self.foresight} s) is not built for {where}: use --mode sync, "
                             f"without --prior-in-loop (or --recovery-foresight 0)")
        return float(self.foresight)


class RecoveryGate:
    """Per episode of a batch (E rows): ``update(t, qvel [E, nv], qpos)`` -> [E] bool, True while recovering;
    ``share`` [E] the blend of the planner's correction each episode keeps then. Torch on the state's device; no
    host sync."""

    def __init__(self, config: RecoveryConfig, dt: float):
        self.config, self.dt = config, dt
        self.average = self.until = self.share = None

    def reset(self) -> None:
        self.average = self.until = self.share = None

    def update(self, t: float, qvel: torch.Tensor, qpos: torch.Tensor) -> torch.Tensor:
        """qvel [E, nv], qpos [E, nq] the worlds' state now: [E] True while recovering (see ``share``)."""
        velocity, yaw_rate = qvel[:, 0:2], qvel[:, 5]
        if self.average is None:  # the episode's first step
            self.average = velocity.clone()
            # float64: the hold's end is compared with a time of tens of seconds (float32 would round it by ~1e-6)
            self.until = torch.full(velocity.shape[:1], -math.inf, dtype=torch.float64, device=velocity.device)
            self.opened = self.until.clone()
            # blend_on 'all': every opening counts as one from behind (the spin rule acts on all of them)
            self.from_behind = torch.full(velocity.shape[:1], self.config.blend_on == "all", device=velocity.device)
            self.share = torch.full(velocity.shape[:1], self.config.blend, dtype=torch.float64, device=velocity.device)
            self.yaw_rate, self.yaw_rate_average = yaw_rate.clone(), yaw_rate.clone()
        jump = measured = velocity - self.average
        # the average is also the planners' drift velocity (CostContext.drift): kept with the gate off too
        self.average = self.average + (self.dt / self.config.time_constant) * jump
        if self.config.speed <= 0:
            return torch.zeros(velocity.shape[:1], dtype=torch.bool, device=velocity.device)
        if self.config.axis != "all" or self.config.blend_on == "forward":
            forward, lateral = heading_components(jump, qpos.to(jump.dtype))
        if self.config.axis != "all":
            measured = lateral if self.config.axis == "lateral" else torch.cat([forward.clamp(max=0), lateral], dim=1)
        disturbed = torch.linalg.vector_norm(measured, dim=1) > self.config.speed
        opening = disturbed & (t > self.until + 1e-9)
        if self.config.blend_on == "forward":  # the jump that opens the gate sets its blend until it closes
            from_behind = (forward > lateral.abs())[:, 0]
            self.share = torch.where(opening, torch.where(from_behind, self.config.blend, 0.0).double(), self.share)
            self.from_behind = torch.where(opening, from_behind, self.from_behind)
        self.opened = torch.where(opening, t, self.opened)
        self.until = torch.where(disturbed, t + self.config.hold, self.until)
        recovering = t <= self.until + 1e-9
        if math.isfinite(self.config.spin):  # a spin soon after a push from behind: the whole correction
            self.share = torch.where(recovering & self.from_behind & self._spinning(yaw_rate)
                                     & (t - self.opened <= self.config.spin_window + 1e-9), 1.0, self.share)
        return recovering

    def _spinning(self, yaw_rate: torch.Tensor) -> torch.Tensor:
        """[E] True where the pelvis' yaw rate (its SPIN_FILTER average) is more than ``spin`` off its running
        average; updates both averages."""
        self.yaw_rate = self.yaw_rate + min(1.0, self.dt / SPIN_FILTER) * (yaw_rate - self.yaw_rate)
        spinning = (self.yaw_rate - self.yaw_rate_average).abs() > self.config.spin
        self.yaw_rate_average = self.yaw_rate_average + (self.dt / self.config.time_constant) * (
            self.yaw_rate - self.yaw_rate_average)
        return spinning

    def keep_whole_correction(self, where: torch.Tensor) -> None:
        """[E] bool: those episodes' gates keep the planner's whole correction until they close (rgb_warp.foresight)."""
        self.share = torch.where(where.to(self.share.device), 1.0, self.share)

    def pushed(self, t: float) -> torch.Tensor | None:
        """[E] True from a push until ``noise_hold`` s after the gate closed (None before the first update)."""
        if self.until is None:
            return None
        return t <= self.until + self.config.noise_hold + 1e-9


def blended(blend, recovering, prior, planned, clip: float = math.inf):
    """The target the world executes: the planned one, or where recovering the prior's plus ``blend`` of the
    planner's correction, each joint's within +-``clip`` (torch [E] mask and [E] blends with [E, J] targets, or a
    bool and a float with numpy [J] targets)."""
    if isinstance(recovering, torch.Tensor):
        kept = (blend[:, None] * (planned - prior)).clamp(-clip, clip)
        return torch.where(recovering[:, None], prior + kept, planned)
    return prior + np.clip(blend * (planned - prior), -clip, clip) if recovering else planned


def heading_components(vector: torch.Tensor, qpos: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """([E, 1], [E, 1]) a world-frame horizontal vector [E, 2] along the pelvis' heading and its left-right axis."""
    cos, sin = heading_cos_sin(qpos)
    return ((cos * vector[:, 0] + sin * vector[:, 1])[:, None], (-sin * vector[:, 0] + cos * vector[:, 1])[:, None])
