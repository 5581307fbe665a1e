"""Probe: the recovery gate's ``pushed`` flag only once the gate has closed (AFTER_GATE=1), so the heading term's
rate_after_push penalty acts from the gate's end until noise_hold s later, not while the gate is open.

    AFTER_GATE=1 python after_gate_probe.py ../../../scripts/evaluate.py ARGS...
"""
import os
import runpy
import sys

from rgb_warp.recovery import RecoveryGate

if os.environ.get("AFTER_GATE") == "1":
    def pushed_after_gate(self, t):
        if self.until is None:
            return None
        return (t > self.until + 1e-9) & (t <= self.until + self.config.noise_hold + 1e-9)

    RecoveryGate.pushed = pushed_after_gate
    print("probe: pushed only after the gate closed")

script = sys.argv[1]
sys.argv = sys.argv[1:]
runpy.run_path(script, run_name="__main__")
