"""Which joints the planner corrects after a push: every `step` s the three largest |executed - prior| joints of
episode 0 (names from the robot model), with the trace of gd_probe/probe (one seed):

    SUITE=full python joint_trace.py ppo stand "forward 20" default 0 3.0 4.2 0.02
"""
import sys

import gd_probe  # noqa: F401  (the probe's patches)
from gd_probe import probe

plain_apply = probe.diag.plain_apply  # diag's trace logging wraps what it calls
NAMES = []


def logged_apply(self, plan, t, q_rl):
    out = plain_apply(self, plan, t, q_rl)
    if not NAMES:
        meta = getattr(self.prior, "meta", None) or getattr(getattr(self.prior, "policy", None), "meta", None)
        NAMES.extend(meta.dof_names if meta is not None else [])
    start, until, step = (float(x) for x in sys.argv[6:9])
    if start <= t <= until and abs((t - start) / step - round((t - start) / step)) < 1e-6:
        d = (out - q_rl.double())[0]
        top = d.abs().argsort(descending=True)[:3].tolist()
        label = lambda j: NAMES[j] if NAMES else str(j)
        print(f"    t {t:.3f} " + " ".join(f"{label(j)} {float(d[j]):+.3f}" for j in top))
    return out


probe.diag.plain_apply = logged_apply
if __name__ == "__main__":
    probe.diag.main()
