import importlib.util
from pathlib import Path

import pytest
import torch

from rgb_warp.assets import ensure_assets
from rgb_warp.prior import Policy
from rgb_warp.robot import build_model, robot_info


@pytest.fixture(scope="session")
def assets():
    return ensure_assets()


@pytest.fixture(scope="session")
def policy(assets):
    return Policy(assets.policies["fastsac"])


@pytest.fixture(scope="session")
def model(policy):
    return build_model(policy.meta.kp, policy.meta.kd)


@pytest.fixture(scope="session")
def info(model):
    return robot_info(model)


@pytest.fixture(autouse=True)
def _torch_threads():
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def setup(assets):
    from rgb_warp.factory import load_setup

    return load_setup("fastsac", assets)


@pytest.fixture(scope="session")
def load_script():
    """scripts/<name>.py as a module (the scripts are not a package)."""
    def load(name: str):
        path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load
