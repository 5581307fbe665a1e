"""The suite on Ray (local mode on this machine's CPU): same episodes and results as the in-process runner."""
import pytest

from rgb_warp.mppi import MPPIConfig
from rgb_warp.suite import run_suite, smoke

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.mark.slow
def test_suite_on_local_ray_equals_in_process(local_ray):
    from rgb_warp.cluster import run_suite_ray

    config = MPPIConfig(num_samples=4)
    seen = []
    on_ray = run_suite_ray(smoke(), config, progress=lambda done, total, r: seen.append((done, total)))
    here = run_suite(smoke(), config)
    assert [(r["controller"], r["seed"]) for r in on_ray] == [(r["controller"], r["seed"]) for r in here]
    for a, b in zip(on_ray, here):  # sync episodes are deterministic: the same numbers in another process
        assert a["lateral_rmse"] == pytest.approx(b["lateral_rmse"], abs=1e-9) and a["fell"] == b["fell"]
    assert seen[-1] == (2, 2)


def test_warp_episodes_need_a_gpu_share(local_ray):
    from rgb_warp.cluster import run_suite_ray

    with pytest.raises(ValueError, match="GPU share"):
        run_suite_ray(smoke(), MPPIConfig(num_samples=4), backend="warp")
    with pytest.raises(RuntimeError, match="has 0"):
        run_suite_ray(smoke(), MPPIConfig(num_samples=4), gpus_per_episode=1.0)


@pytest.mark.slow
def test_batched_suite_on_local_ray_equals_in_process(local_ray):
    from rgb_warp.cluster import run_suite_ray

    config = MPPIConfig(num_samples=4)
    on_ray = run_suite_ray(smoke(), config, engine="batched")
    here = run_suite(smoke(), config)
    key = lambda r: (r["controller"], r["seed"])
    assert sorted(map(key, on_ray)) == sorted(map(key, here)) and {r["engine"] for r in on_ray} == {"batched"}
    for a in on_ray:
        b = next(r for r in here if key(r) == key(a))
        assert a["lateral_rmse"] == b["lateral_rmse"] and a["fell"] == b["fell"]  # bit for bit on the CPU


def test_sweep_settings_on_local_ray_equal_in_process(local_ray, capsys):
    """scripts/sweep.py --ray: each setting a Ray task (its seeds one batch); the same lines as in-process."""
    import json
    import runpy
    from pathlib import Path

    sweep = runpy.run_path(str(Path(__file__).resolve().parent.parent / "scripts" / "sweep.py"))
    args = ['"rl"', '{"num_samples": 4}', "--seed", "0", "1", "--duration", "0.2"]
    outputs = []
    for extra in (["--ray"], []):
        assert sweep["main"](args + extra) == 0
        outputs.append([json.loads(line) for line in capsys.readouterr().out.splitlines()])
    strip = lambda lines: [{k: v for k, v in line.items() if k != "wall_s"} for line in lines]
    assert strip(outputs[0]) == strip(outputs[1]) and len(outputs[0]) == 6  # 2 settings x (2 seeds + a mean)
