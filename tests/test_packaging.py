"""The wheel built from the tree holds every module of the four packages and the zoo's YAML."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {
    "dagger_gym": "dagger_gym",
    "wrappers": "dagger_gym/wrappers",
    "trainers": "dagger_gym/trainers",
    "zoo": "dagger_gym/zoo",
}


def build_wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel built from the tree, once per test session.

    Shared with tests/test_import_paths.py; the session's base temp folder, rather than a
    fixture's cache, is what both modules see, however pytest names this module.
    """
    import build  # noqa: F401  (the test extra installs it: fail, don't skip, without it)

    outdir = tmp_path_factory.getbasetemp() / "dagger-gym-wheel"
    built = sorted(outdir.glob("dagger_gym-*.whl"))
    if built:
        return built[0]
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "build",
            "--wheel",
            "--no-isolation",
            "--outdir",
            str(outdir),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    (wheel,) = outdir.glob("dagger_gym-*.whl")
    return wheel


@pytest.fixture(scope="session")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_wheel(tmp_path_factory)


def test_wheel_contains_all_packages_and_yaml(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = set()
    for folder, target in FOLDERS.items():
        for path in (ROOT / folder).rglob("*"):
            if path.suffix in {".py", ".yml"} and "__pycache__" not in path.parts:
                relative = path.relative_to(ROOT / folder).as_posix()
                expected.add(f"{target}/{relative}")
    expected.add("dagger_gym/py.typed")
    missing = expected - names
    assert not missing, f"missing from the wheel: {sorted(missing)}"


def test_make_imports_the_package_on_demand():
    env = gym.make("dagger_gym:DaggerGym/Handwriting-v0", synthetic=True)
    assert env.action_space == gym.spaces.Discrete(26)
