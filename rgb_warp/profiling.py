"""Planner throughput: plan latency vs bare physics, per backend and sample count."""
from __future__ import annotations

import functools
import platform
import time
from dataclasses import replace

import mujoco
import numpy as np
import torch

from rgb_warp import spline
from rgb_warp.backends.base import SimState
from rgb_warp.controllers import RLController
from rgb_warp.factory import Setup, load_setup, make_backend
from rgb_warp.mppi import KnotMPPI, MPPIConfig
from rgb_warp.robot import PlannerModelOptions, standing_state
from rgb_warp.rollout_prior import COMMAND_CHANNELS, PriorContext, RolloutPrior, policy_steps
from rgb_warp.tasks import get_task


def walking_state(setup: Setup, seconds: float = 0.75) -> SimState:
    """A mid-stride state from a pure-RL walk in the world model: realistic contacts for timing."""
    model = setup.world
    data = standing_state(model)
    ctrl = RLController(setup.policy, setup.info.q_default, (1.0, 0.0, 0.0), model.opt.timestep)
    ctrl.reset(data)
    for _ in range(int(seconds / model.opt.timestep)):
        data.ctrl[:] = ctrl.act(data)
        mujoco.mj_step(model, data)
    return SimState.from_data(data)


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _stats(samples_s: list[float]) -> dict:
    ms = np.array(samples_s) * 1e3
    return {"mean_ms": float(ms.mean()), "median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)),
            "std_ms": float(ms.std()), "n": int(ms.size)}


def noisy_targets(planner: KnotMPPI, mean_knots: torch.Tensor) -> torch.Tensor:
    """Dense targets [N, T, J] like a plan's rollouts execute: bare-physics timings use the same kind of noise
    as the plans (noise makes the solver work harder)."""
    mean = mean_knots.to(planner.device)
    return spline.interpolate(planner.clip(mean + planner.sampler(mean)), planner.W)


def profile_one(setup: Setup, backend_name: str, num_samples: int, plans: int, warmup: int,
                config: MPPIConfig | None = None, capture_plan: bool = True, **warp_options) -> dict:
    base = config or MPPIConfig()
    config = MPPIConfig(**{**base.__dict__, "num_samples": num_samples})
    backend = make_backend(backend_name, setup.planner_model, config, **warp_options)
    rollout_prior = context = None
    if config.prior_in_loop:
        rollout_prior = RolloutPrior(setup.policy, setup.info.q_default, num_samples, backend.device)
        later = policy_steps(config.horizon) - 1
        context = PriorContext(np.zeros(setup.policy.num_joints), np.zeros((later, 2)),
                               np.tile([1.0, 0.0, 0.0], (later, 1)))
    planner = KnotMPPI(config, backend, setup.info.joint_names, torch.tensor(setup.info.joint_range),
                       get_task("straight_walk").cost(), setup.gains(), capture_plan=capture_plan,
                       rollout_prior=rollout_prior)
    plan = functools.partial(planner.plan, prior_context=context)
    state = walking_state(setup)
    planner.reset(state.qpos)
    mean = torch.tensor(setup.info.q_default, dtype=torch.float32)
    if config.prior_in_loop:  # and no command offset
        mean = torch.cat([mean, torch.zeros(COMMAND_CHANNELS)])
    mean = mean.expand(config.num_knots, -1)
    targets = noisy_targets(planner, mean)[..., : planner.num_joints].contiguous()
    device = backend.device
    for _ in range(warmup):
        plan(state, mean)
        backend.rollout(state, targets)
    _sync(device)
    plan_times, physics_times = [], []
    for _ in range(plans):
        t0 = time.perf_counter()
        plan(state, mean)
        _sync(device)
        plan_times.append(time.perf_counter() - t0)
    for _ in range(plans):
        t0 = time.perf_counter()
        backend.rollout(state, targets)
        _sync(device)
        physics_times.append(time.perf_counter() - t0)
    plan, physics = _stats(plan_times), _stats(physics_times)
    steps = num_samples * planner.horizon_steps
    niter = getattr(backend, "solver_niter", None)  # Warp: Newton iterations of the horizon's last step
    solver = {} if niter is None else {"solver_niter_mean": float(niter.float().mean()),
                                       "solver_niter_max": int(niter.max())}
    return {
        **solver,
        "backend": backend.name,
        "num_samples": num_samples,
        "horizon_steps": planner.horizon_steps,
        "horizon": config.horizon,
        "prior_in_loop": config.prior_in_loop,
        "plan": plan,
        "physics": physics,
        "plan_over_physics": plan["median_ms"] / physics["median_ms"],
        "planner_share": max(0.0, 1.0 - physics["median_ms"] / plan["median_ms"]),
        "steps_per_s": steps / (plan["median_ms"] / 1e3),
        "graph": planner.graph_mode,  # "plan": whole iteration; "horizon": physics only (Warp CPU or CUDA graph)
        "device": device_name(device),
    }


# Planner-model levers of issue 6, each alone and combined: (model options, WarpBackend options).
LEVERS: dict[str, tuple[PlannerModelOptions, dict]] = {
    "full, sensors on (before)": (PlannerModelOptions(sensors=True, prune=False), {}),
    "full, not pruned": (PlannerModelOptions(prune=False), {}),
    "full": (PlannerModelOptions(), {}),
    "tolerance 1e-5": (PlannerModelOptions(tolerance=1e-5), {}),
    "no frictionloss": (PlannerModelOptions(frictionloss=False), {}),
    "no tendon limits": (PlannerModelOptions(tendon_limits=False), {}),
    "3 foot capsules": (PlannerModelOptions(foot_capsules=(2, 4, 6)), {}),
    "foot-floor pairs only": (PlannerModelOptions(geom_contacts=False), {}),
    "Newton 4 it, ls 10": (PlannerModelOptions(iterations=4, ls_iterations=10), {}),
    "dt 0.004": (PlannerModelOptions(timestep=0.004), {}),
    "full, dense Jacobian": (PlannerModelOptions(jacobian="dense"), {}),
    "lean": (PlannerModelOptions.lean(), {}),
    "lean, dt 0.004": (PlannerModelOptions.lean(0.004), {}),
    "lean, pairs only, dt 0.004": (PlannerModelOptions.fast(0.004), {}),
    "lean, pairs only, dt 0.004, fixed iterations": (PlannerModelOptions.fast(0.004), {"solver_early_exit": False}),
    "lean, pairs only, dt 0.004, implicitfast": (replace(PlannerModelOptions.fast(0.004), integrator="implicitfast"),
                                                  {}),
    "lean, pairs only, dt 0.004, dense Jacobian": (replace(PlannerModelOptions.fast(0.004), jacobian="dense"), {}),
    "fast, not pruned": (replace(PlannerModelOptions.fast(), prune=False), {}),
    "fast (lean, pairs only, dt 0.005)": (PlannerModelOptions.fast(), {}),
    "fast, dense Jacobian": (replace(PlannerModelOptions.fast(), jacobian="dense"), {}),
    "fast, fixed iterations": (PlannerModelOptions.fast(), {"solver_early_exit": False}),
    "fast, Newton 2 it.": (replace(PlannerModelOptions.fast(), iterations=2), {}),
    "fast, dt 0.02/3": (PlannerModelOptions.fast(0.02 / 3), {}),
    "fast, dt 0.01": (PlannerModelOptions.fast(0.01), {}),
    "fast, dt 0.01, fixed iterations": (PlannerModelOptions.fast(0.01), {"solver_early_exit": False}),
}


def profile_levers(samples: list[int], plans: int, warmup: int, policy: str = "fastsac",
                   names: list[str] | None = None) -> list[dict]:
    """Warp plan latency and bare physics for each planner-model lever (one row per lever and N)."""
    rows = []
    for name in names or list(LEVERS):
        options, warp_options = LEVERS[name]
        setup = load_setup(policy, planner=options)
        for n in samples:
            row = {"lever": name, **profile_one(setup, "warp", n, plans, warmup, **warp_options)}
            rows.append(row)
            print(f"{name:>36} N={n:>5}  plan {row['plan']['median_ms']:7.2f} ms (mean {row['plan']['mean_ms']:.2f},"
                  f" p95 {row['plan']['p95_ms']:.2f})"
                  f"  physics {row['physics']['median_ms']:7.2f} ms  T={row['horizon_steps']}"
                  f"  niter {row.get('solver_niter_mean', float('nan')):.1f}/{row.get('solver_niter_max', -1)}"
                  f"  graph={row['graph']}", flush=True)
    return rows


def kernel_breakdown(setup: Setup, num_samples: int = 128, top: int = 25) -> dict:
    """Per-kernel GPU time of one eager horizon (Warp's activity timing): where the physics time goes."""
    import warp as wp

    config = MPPIConfig(num_samples=num_samples)
    backend = make_backend("warp", setup.planner_model, config, use_graph=False)  # eager: one launch each
    planner = KnotMPPI(config, backend, setup.info.joint_names, torch.tensor(setup.info.joint_range),
                       get_task("straight_walk").cost(), capture_plan=False)
    mean = torch.tensor(setup.info.q_default, dtype=torch.float32).expand(config.num_knots, -1)
    targets = noisy_targets(planner, mean)
    backend.load_state(walking_state(setup))
    backend.run_loaded(targets)
    wp.timing_begin(cuda_filter=wp.TIMING_KERNEL)
    backend.run_loaded(targets)
    results = wp.timing_end()
    by_name: dict[str, list[float]] = {}
    for r in results:
        by_name.setdefault(r.name, []).append(r.elapsed)
    rows = sorted(((k, len(v), sum(v)) for k, v in by_name.items()), key=lambda x: -x[2])
    total = sum(r[2] for r in rows)
    T = backend.horizon_steps
    print(f"\nkernel breakdown, N={num_samples}, {T} eager steps: {len(results)} launches"
          f" ({len(results) / T:.0f} per step), kernel time {total:.2f} ms")
    for name, count, ms in rows[:top]:
        print(f"  {ms:7.3f} ms {100 * ms / total:5.1f} %  x{count:<4d} {name}")
    return {"num_samples": num_samples, "steps": T, "launches": len(results), "kernel_ms": total,
            "kernels": [{"name": n, "count": c, "ms": t} for n, c, t in rows]}


def count_launches(model: mujoco.MjModel, state: SimState) -> dict:
    """Kernel launches of one ``mjw.step`` from ``state`` (launches of size zero left out), counted on Warp's CPU
    device with the solver at fixed iteration counts: at small N a GPU plan costs ~7 us per launch (README), so
    these counts track GPU latency on a machine without a GPU. Returns the launches outside the solver loop,
    per solver iteration, and per step at the model's iteration cap (what a capped planner model runs)."""
    import collections

    import mujoco_warp as mjw
    import warp as wp

    import rgb_warp.backends.warp  # noqa: F401  (Warp's log level)

    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:], data.qacc_warmstart[:] = state.qpos, state.qvel, state.qacc_warmstart
    mujoco.mj_forward(model, data)
    launch = wp.launch

    def launches(m, d, iterations: int) -> collections.Counter:
        counts: collections.Counter = collections.Counter()

        def counting(kernel, dim, *args, **kwargs):
            if int(np.prod(dim)) > 0:
                counts[getattr(kernel, "key", str(kernel))] += 1
            return launch(kernel, dim, *args, **kwargs)

        m.opt.iterations = iterations
        mjw.step(m, d)  # compile outside the count
        wp.launch = counting
        try:
            mjw.step(m, d)
        finally:
            wp.launch = launch
        return counts

    with wp.ScopedDevice("cpu"):
        m = mjw.put_model(model)
        d = mjw.put_data(model, data, nworld=1)
        m.opt.graph_conditional = False
        m.opt.warn_overflow = 0  # the iteration limits are hit on purpose here
        one, two = (sum(launches(m, d, k).values()) for k in (1, 2))
        capped = launches(m, d, model.opt.iterations)
    per_iteration = two - one
    return {"outside_solver_loop": one - per_iteration, "per_solver_iteration": per_iteration,
            "iterations_cap": int(model.opt.iterations), "at_cap": sum(capped.values()),
            "kernels_at_cap": dict(capped.most_common())}


def device_name(device: torch.device) -> str:
    if device.type == "cuda":
        return torch.cuda.get_device_name(device)
    return f"CPU ({platform.processor() or platform.machine()}, {torch.get_num_threads()} torch threads)"


def environment() -> dict:
    info = {"torch": torch.__version__, "mujoco": mujoco.__version__, "cpu_count": __import__("os").cpu_count()}
    try:
        import mujoco_warp
        import warp as wp

        info["warp"] = wp.__version__
        info["mujoco_warp"] = getattr(mujoco_warp, "__version__", "4.0.0")
    except ImportError:
        pass
    if torch.cuda.is_available():
        info["gpu"] = torch.cuda.get_device_name(0)
        info["cuda"] = torch.version.cuda
        try:
            import subprocess

            info["driver"] = subprocess.run(["nvidia-smi", "--query-gpu=driver_version", "--format=csv,noheader"],
                                            capture_output=True, text=True).stdout.strip()
        except OSError:
            pass
    return info


def rollout_overhead(setup: Setup, num_samples: int = 128, horizon_steps: int = 10, repeats: int = 5) -> dict:
    """mujoco.rollout against N x T raw mj_step calls, same start state and noisy targets."""
    from mujoco import rollout as mj_rollout

    model = setup.planner_model
    state = walking_state(setup)
    config = MPPIConfig(num_samples=num_samples)
    rng = np.random.default_rng(0)
    targets = setup.info.q_default + rng.normal(0, config.sigma, (num_samples, 1, model.nu))
    targets = np.repeat(targets, horizon_steps, axis=1)
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data.qpos[:], data.qvel[:], data.time = state.qpos, state.qvel, state.time
    x0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, x0, spec)

    def raw():
        for n in range(num_samples):
            mujoco.mj_setState(model, data, x0, spec)
            data.qacc_warmstart[:] = state.qacc_warmstart
            for t in range(horizon_steps):
                data.ctrl[:] = targets[n, t]
                mujoco.mj_step(model, data)

    def best(fn):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return min(times) * 1e3

    out = {"raw_mj_step_ms": best(raw), "num_samples": num_samples, "horizon_steps": horizon_steps}
    for nthread in sorted({1, __import__("os").cpu_count() or 1}):
        datas = [mujoco.MjData(model) for _ in range(nthread)]
        with mj_rollout.Rollout(nthread=nthread) as pool:
            run = lambda: pool.rollout(model, datas, x0[None], targets, initial_warmstart=state.qacc_warmstart[None])
            out[f"rollout_{nthread}_threads_ms"] = best(run)
    return out
