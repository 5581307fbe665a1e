import sys, time, numpy as np, torch
from rgb_warp.factory import load_setup
from rgb_warp.config import PlannerModelConfig
from rgb_warp.batched.runner import Episode, run_batch
from rgb_warp.mppi import MPPIConfig
from rgb_warp.metrics import episode_metrics
from rgb_warp.suite import robust
torch.set_num_threads(2)
# argv: prior task push(none|push) [term.param=value ...]
prior, task, push = sys.argv[1:4]
cases = [c for c in robust(5) if c.prior == prior and c.task.name == task and (c.push == "none") == (push == "none")]
def tweak(t):
    for kv in sys.argv[4:]:
        k, v = kv.split("="); term, name = k.split(".")
        t = t.with_param(term, name, float(v))
    return t
setup = load_setup(prior, planner=PlannerModelConfig().options())
t0 = time.time(); res = run_batch(setup, [Episode(tweak(c.task), c.seed) for c in cases], "rgb", MPPIConfig(), "mujoco")
m = [episode_metrics(r.trajectory, c.task)["lateral_rmse"] for c, r in zip(cases, res)]
print(sys.argv[1:], "lateral", " ".join("%.3f" % x for x in m), "mean %.4f" % np.mean(m), "fell", sum(r.trajectory.fell for r in res), "%.0f s" % (time.time() - t0), flush=True)
