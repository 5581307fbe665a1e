import shutil

import pytest

from rgb_warp import assets as A


def test_cache_holds_verified_files(assets):
    manifest = A.load_manifest()
    for package in manifest.values():
        for rel, digest in package["files"].items():
            assert A.sha256_of(assets.root / rel) == digest
    assert set(assets.policies) == {"fastsac", "ppo"}


def test_local_copy_is_used_without_network(assets, tmp_path, monkeypatch):
    for rel in list(A.POLICY_FILES.values()) + list(A.load_manifest()["holosoma"]["files"]):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(assets.root / rel, tmp_path / rel)
    monkeypatch.setenv(A.ENV_WHEELS, str(tmp_path / "no_wheels_here"))  # any download attempt would fail
    monkeypatch.setenv(A.ENV_ROOT, str(tmp_path))
    local = A.ensure_assets()
    assert local.root == tmp_path and local.scene_xml.is_file() and not local.has_meshes


def test_corrupt_cache_is_reported(assets, tmp_path):
    rel = A.POLICY_FILES["ppo"]
    for r in [rel] + list(A.load_manifest()["holosoma"]["files"]) + [A.POLICY_FILES["fastsac"]]:
        (tmp_path / r).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(assets.root / r, tmp_path / r)
    (tmp_path / rel).write_bytes(b"not the policy")
    with pytest.raises(A.AssetError, match="checksum mismatch"):
        A.ensure_assets(tmp_path)


def test_missing_wheel_gives_actionable_error(tmp_path, monkeypatch):
    (tmp_path / "wheels").mkdir()
    monkeypatch.setenv(A.ENV_WHEELS, str(tmp_path / "wheels"))
    with pytest.raises(A.AssetError, match="holds no wheel"):
        A.ensure_assets(tmp_path / "cache")


def test_wrong_wheel_checksum_is_refused(tmp_path, monkeypatch):
    wheels = tmp_path / "wheels"
    wheels.mkdir()
    (wheels / "holosoma-0.0.3-py3-none-any.whl").write_bytes(b"tampered")
    monkeypatch.setenv(A.ENV_WHEELS, str(wheels))
    with pytest.raises(A.AssetError, match="refusing to use it"):
        A.ensure_assets(tmp_path / "cache")


def test_unknown_policy_name(assets):
    with pytest.raises(A.AssetError, match="neither a shipped policy"):
        A.policy_path("sac_v2", assets)
