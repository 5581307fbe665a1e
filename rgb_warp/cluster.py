"""The suite's episodes as Ray tasks: across the GPUs (and CPUs) of one machine or of a Ray cluster.

Optional (`pip install -e ".[cluster]"`). Each episode is one task; an RGB episode asks for ``gpus_per_episode``
of a GPU (Ray sets CUDA_VISIBLE_DEVICES for it: 1 runs one episode per GPU at a time, 0.25 four), a pure-RL one
none; each asks Ray for ``cpus_per_episode`` cores (Ray counts them but does not pin: the plain-MuJoCo backend's
thread pool still sizes itself from the process's affinity). Worker processes are reused, so each loads the robot
and the policy once. With the batched engine each task is one batch of episodes (rgb_warp.suite.batches) and
the GPU share is the batch's.
"""
from __future__ import annotations

import os

from rgb_warp.suite import (
    SYNC,
    BatchJob,
    Case,
    EpisodeJob,
    batch_jobs,
    check_suite_loop,
    episode_jobs,
    single_episode_jobs,
)


def _run(job: EpisodeJob | BatchJob) -> list[dict]:
    """A Ray task: one job's records (an episode's one, a batch's several), torch on the cores Ray gave it."""
    import torch

    torch.set_num_threads(max(1, int(os.environ.get("RGB_WARP_EPISODE_THREADS", "1"))))
    records = job.run()
    return records if isinstance(records, list) else [records]


def run_suite_ray(cases: list[Case], planner_config, backend: str = "mujoco", address: str | None = None,
                  gpus_per_episode: float = 0.0, cpus_per_episode: float = 1.0, progress=None,
                  engine: str = "episodes", batch_size: int = 64, robustness=None,
                  done=frozenset(), loop=SYNC) -> list[dict]:
    """Every case with pure RL and with RGB (less the episodes in ``done``), as Ray tasks (an episode each, or
    with engine 'batched' a batch each); results in the order of run_suite's. ``loop``: as run_suite's."""
    check_suite_loop(loop, engine)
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
    task = ray.remote(num_cpus=cpus_per_episode, num_gpus=gpus_per_episode)(_run)
    if engine == "batched":
        jobs = batch_jobs(cases, planner_config, backend, batch_size, robustness, done)
    else:
        jobs = single_episode_jobs(cases, planner_config, backend, robustness, done, loop)
    # the prior alone runs on the CPU (episodes engine): no GPU share for it; a batch of RL worlds may use one
    gpu_free = engine != "batched" or backend != "warp"
    index = {(task.options(num_gpus=0) if job.kind == "rl" and gpu_free else task).remote(job): k
             for k, job in enumerate(jobs)}
    results: list[list[dict] | None] = [None] * len(jobs)
    total = len(episode_jobs(cases, done))
    pending, finished = list(index), 0
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        k = index[ready[0]]
        results[k] = ray.get(ready[0])
        for record in results[k]:
            finished += 1
            if progress:
                progress(finished, total, record)
    return [record for records in results for record in records]
