"""The suite's episodes as Ray tasks: across the GPUs (and CPUs) of one machine or of a Ray cluster.

Optional (`pip install -e ".[cluster]"`). Each episode is one task; an RGB episode asks for ``gpus_per_episode``
of a GPU (Ray sets CUDA_VISIBLE_DEVICES for it: 1 runs one episode per GPU at a time, 0.25 four), a pure-RL one
none; each asks Ray for ``cpus_per_episode`` cores (Ray counts them but does not pin: the plain-MuJoCo backend's
thread pool still sizes itself from the process's affinity). Worker processes are reused, so each loads the robot
and the policy once.
"""
from __future__ import annotations

import os

from rgb_warp.suite import Case, _run_job

_REMOTE = None


def _episode(job):
    import torch

    torch.set_num_threads(max(1, int(os.environ.get("RGB_WARP_EPISODE_THREADS", "1"))))
    return _run_job(job)


def run_suite_ray(cases: list[Case], planner_config, backend: str = "mujoco", address: str | None = None,
                  gpus_per_episode: float = 0.0, cpus_per_episode: float = 1.0, progress=None) -> list[dict]:
    """Every case with pure RL and with RGB, as Ray tasks; results in the order of run_suite's."""
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError('Ray is not installed: pip install -e ".[cluster]"') from exc
    if backend == "warp" and gpus_per_episode <= 0:
        raise ValueError("the warp backend's episodes need a GPU share: set gpus_per_episode > 0")
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {"RGB_WARP_EPISODE_THREADS": str(max(1, int(cpus_per_episode)))}})
    resources = ray.cluster_resources()
    if gpus_per_episode > 0 and resources.get("GPU", 0) < gpus_per_episode:
        raise RuntimeError(f"the Ray cluster has {resources.get('GPU', 0)} GPUs; an episode asks for "
                           f"{gpus_per_episode}")
    episode = ray.remote(num_cpus=cpus_per_episode, num_gpus=gpus_per_episode)(_episode)
    jobs = [(case, kind, planner_config, backend) for case in cases for kind in ("rl", "rgb")]
    # the prior alone runs on the CPU: no GPU share for it
    index = {(episode.options(num_gpus=0) if job[1] == "rl" else episode).remote(job): k
             for k, job in enumerate(jobs)}
    results: list[dict | None] = [None] * len(jobs)
    pending = list(index)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        k = index[done[0]]
        results[k] = ray.get(done[0])
        if progress:
            progress(sum(r is not None for r in results), len(jobs), results[k])
    return results
