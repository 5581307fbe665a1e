"""Probe: a shield with the prior as its fallback, after a push. Patches SyncRGB.act (episodes engine): at every
policy step while the robot recovers from a push (RecoveryGate.pushed: from the gate's opening until its noise hold
ends), the world's model is stepped from the world's state (no push: the controller is not told of it) one policy
period with the latest plan as the world would execute it, then LOOK s with the prior alone. Where that forecast
falls (pelvis below the loop's FALL_HEIGHT) and the prior alone from now does not, the world executes the prior
alone for that policy period. RULE=2 (env): also, while the gate is open, where the prior alone from now falls,
the gate's share of the planner's correction becomes 1 until it closes. Prints per episode the forecasts that fell.
Usage: [LOOK=2] python shield_probe.py -- <scripts/evaluate.py arguments> (use --engine episodes)"""
import math
import os
import runpy
import sys

import mujoco

import rgb_warp.controllers.sync as sync
import rgb_warp.suite as suite
from rgb_warp.loop import FALL_HEIGHT
from rgb_warp.prior import POLICY_DT

look = float(os.environ.get("LOOK", 2.0))
rule = int(os.environ.get("RULE", 1))
assert sys.argv[1] == "--"
original_act = sync.SyncRGB.act


def forecast(self, data, first_target, with_plan):
    """Seconds until the forecast falls, or None."""
    model, d = self._probe_model, self._probe_d
    d.time = data.time
    d.qpos[:], d.qvel[:], d.act[:], d.qacc_warmstart[:] = data.qpos, data.qvel, data.act, data.qacc_warmstart
    d.xfrc_applied[:] = 0
    prior = self.prior.forecaster()
    recovering = bool(self.gate.until[0] + 1e-9 >= data.time)
    for k in range(int(round(look / model.opt.timestep))):
        if k == 0:
            d.ctrl[:] = first_target
        else:
            q_rl = prior.act(d)
            planned = with_plan and k < prior.decimation
            d.ctrl[:] = self.executed(recovering, self._latest, d.time, q_rl, record=False) if planned else q_rl
        mujoco.mj_step(model, d)
        if d.qpos[2] < FALL_HEIGHT:
            return d.time - data.time
    return None


def act(self, data):
    q = original_act(self, data)
    t = float(data.time)
    if not hasattr(self, "_probe_d"):
        self._probe_d = mujoco.MjData(self._probe_model)
    if getattr(self, "_probe_episode", None) != id(self.stats):  # a new episode (reset replaces the stats)
        self._probe_episode, self._shield_until, self._probe_log = id(self.stats), -math.inf, []
    self._probe_data = data
    if self.active and self.prior.stepped and self.pushed(t):
        shield = False
        plan_fall = forecast(self, data, q, with_plan=True)
        gate_open = bool(self.gate.until[0] + 1e-9 >= t)
        if plan_fall is not None or (rule == 2 and gate_open):
            prior_fall = forecast(self, data, self.prior.q_des, with_plan=False)
            shield = plan_fall is not None and prior_fall is None
            if rule == 2 and gate_open and prior_fall is not None:
                self.gate.share[0] = 1.0
        if plan_fall is not None:
            self._probe_log.append((round(t, 2), round(plan_fall, 2),
                                    None if prior_fall is None else round(prior_fall, 2)))
        self._shield_until = t + POLICY_DT - 1e-9 if shield else -math.inf
    if t < self._shield_until:
        return self.prior.q_des
    return q


_make = suite.make_controller


def make_controller(setup, *args, **kwargs):
    controller = _make(setup, *args, **kwargs)
    controller._probe_model = setup.world
    end = getattr(controller, "end_episode", None)

    def end_episode():
        data, log = getattr(controller, "_probe_data", None), getattr(controller, "_probe_log", None)
        if data is not None:
            print(f"[shield] fell={data.qpos[2] < FALL_HEIGHT} t={data.time:.2f} forecasts falling "
                  f"(t, with plan, prior alone): {log}", flush=True)
        if end is not None:
            end()
    controller.end_episode = end_episode
    return controller


sync.SyncRGB.act = act
suite.make_controller = make_controller
sys.argv = ["evaluate.py", *sys.argv[2:]]
runpy.run_path("/work/main/scripts/evaluate.py", run_name="__main__")
