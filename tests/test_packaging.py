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


def test_wheel_contains_all_packages_and_yaml(tmp_path):
    pytest.importorskip("build")
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "build",
            "--wheel",
            "--no-isolation",
            "--outdir",
            str(tmp_path),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    (wheel,) = tmp_path.glob("dagger_gym-*.whl")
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
