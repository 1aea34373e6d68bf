"""Every import path of the package works: checkout root, another folder, editable, wheel.

The distribution maps the outer folders ``trainers/``, ``wrappers/`` and ``zoo/`` into the
``dagger_gym`` namespace (docs/architecture.md, "Layout"). Each case runs the README's imports in a
fresh interpreter and checks where every module came from, so a case cannot pass on another
install's files.
"""

from __future__ import annotations

import importlib.util
import json
import os
import site
import subprocess
import sys
import venv
from collections.abc import Sequence
from pathlib import Path

import pytest
from test_packaging import build_wheel

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("trainers", "wrappers", "zoo")
PROBE = """
import importlib, json, sys
from dagger_gym.trainers import DAgger
from dagger_gym.wrappers import QueryExpert
import dagger_gym, dagger_gym.trainers, dagger_gym.wrappers, dagger_gym.zoo

def importable(name):
    try:
        importlib.import_module(name)
    except ModuleNotFoundError:
        return False
    return True

importlib.reload(dagger_gym)
print(json.dumps({
    "dagger_gym": dagger_gym.__file__,
    "trainers": dagger_gym.trainers.__file__,
    "wrappers": dagger_gym.wrappers.__file__,
    "zoo": dagger_gym.zoo.__file__,
    "trainers.dagger": sys.modules[DAgger.__module__].__file__,
    "wrappers.query_expert": sys.modules[QueryExpert.__module__].__file__,
    "algos": dagger_gym.zoo.available_algos(),
    "strays": [n for n in ("dagger_gym.tests", "dagger_gym.benchmarks", "dagger_gym.numpy")
               if importable(n)],
    "finders": sum(type(f).__name__ == "_SourceTreeFinder" for f in sys.meta_path),
}))
"""


def run_probe(
    cwd: Path,
    python: Path | str = sys.executable,
    pythonpath: Sequence[Path] = (),
    no_site: bool = False,
) -> dict:
    """The probe's report, run by ``python`` in ``cwd``; ``no_site`` skips site-packages' .pth."""
    env = {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH", "PYTHONSAFEPATH"}}
    if pythonpath:
        env["PYTHONPATH"] = os.pathsep.join(str(p) for p in pythonpath)
    flags = ["-S"] if no_site else []
    result = subprocess.run(
        [str(python), *flags, "-c", PROBE],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, f"the README's imports fail in {cwd}:\n{result.stderr[-3000:]}"
    return json.loads(result.stdout.splitlines()[-1])


def tree_files(root: Path) -> dict[str, Path]:
    """Where each module lives in a checkout."""
    files = {"dagger_gym": root / "dagger_gym" / "__init__.py"}
    files |= {name: root / name / "__init__.py" for name in PACKAGES}
    return files | {
        "trainers.dagger": root / "trainers" / "algorithms" / "dagger.py",
        "wrappers.query_expert": root / "wrappers" / "query_expert.py",
    }


def installed_files(site_dir: Path) -> dict[str, Path]:
    """Where each module lives in an installed wheel."""
    package = site_dir / "dagger_gym"
    files = {"dagger_gym": package / "__init__.py"}
    files |= {name: package / name / "__init__.py" for name in PACKAGES}
    return files | {
        "trainers.dagger": package / "trainers" / "algorithms" / "dagger.py",
        "wrappers.query_expert": package / "wrappers" / "query_expert.py",
    }


def assert_loaded_from(report: dict, expected: dict[str, Path], finders: int) -> None:
    got = {name: Path(report[name]).resolve() for name in expected}
    assert got == {name: path.resolve() for name, path in expected.items()}
    assert "dagger" in report["algos"], "the zoo's YAML files are not found"
    assert report["strays"] == [], "only the three outer folders may join the namespace"
    assert report["finders"] == finders, "the checkout's finder is installed iff in a checkout"


def site_dirs() -> list[Path]:
    """This interpreter's site-packages folders, where the project's dependencies are."""
    dirs = [*site.getsitepackages()]
    if site.ENABLE_USER_SITE:
        dirs.append(site.getusersitepackages())
    return [Path(d) for d in dirs if Path(d).is_dir()]


@pytest.fixture(scope="module")
def wheel_target(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel installed with ``pip install --target``: a regular install, in its own folder."""
    wheel = build_wheel(tmp_path_factory)
    target = tmp_path_factory.mktemp("wheel-install")
    _pip("install", "--no-deps", "--no-index", "--target", str(target), str(wheel))
    return target


@pytest.fixture(scope="module")
def deps_only(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Links to everything in this interpreter's site-packages except dagger-gym itself.

    Whatever install of dagger-gym the test runs in (a regular one in CI, an editable one in a
    developer's venv) must not supply the modules a case expects from elsewhere: a regular
    install on ``sys.path`` would shadow an editable one, whose finder setuptools appends after
    Python's path finder.
    """
    folder = tmp_path_factory.mktemp("deps-only")
    for site_dir in site_dirs():
        for entry in site_dir.iterdir():
            name = entry.name
            own = name.startswith(("dagger_gym", "__editable__.dagger_gym", "__editable___dagger"))
            if not own and not (folder / name).exists():
                (folder / name).symlink_to(entry)
    return folder


def _pip(*args: str) -> None:
    if importlib.util.find_spec("pip") is None:
        pytest.skip("pip is needed to install the wheel or the editable package")
    result = subprocess.run(
        [sys.executable, "-m", "pip", "--disable-pip-version-check", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-3000:]


def test_checkout_root_in_this_environment():
    assert_loaded_from(run_probe(ROOT), tree_files(ROOT), finders=1)


def test_checkout_root_with_a_regular_install(wheel_target):
    # The README's `pip install .` then Python in the checkout: the checkout's dagger_gym/
    # shadows the installed one; -S keeps a developer's editable finder from hiding a failure.
    report = run_probe(ROOT, pythonpath=[wheel_target, *site_dirs()], no_site=True)
    assert_loaded_from(report, tree_files(ROOT), finders=1)


def test_other_folder_in_this_environment(tmp_path):
    # Whatever this environment's install is, the sub-packages come from the same one.
    report = run_probe(tmp_path)
    package = Path(report["dagger_gym"]).parent
    if (package / "trainers").is_dir():
        assert_loaded_from(report, installed_files(package.parent), finders=0)
    else:  # an editable install: the modules stay in the checkout
        assert_loaded_from(report, tree_files(package.parent), finders=1)


def test_installed_wheel_from_other_folder(wheel_target, tmp_path):
    report = run_probe(tmp_path, pythonpath=[wheel_target])
    assert_loaded_from(report, installed_files(wheel_target), finders=0)


def test_editable_install(deps_only, tmp_path):
    environment = tmp_path / "venv"
    venv.create(environment, with_pip=False)
    python = environment / "bin" / "python"
    (purelib,) = environment.glob("lib/python*/site-packages")
    (purelib / "deps_only.pth").write_text(f"{deps_only}\n", encoding="utf-8")
    _pip(
        "--python",
        str(python),
        "install",
        "--no-deps",
        "--no-index",
        "--no-build-isolation",
        "--editable",
        str(ROOT),
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for cwd in (elsewhere, ROOT):
        assert_loaded_from(run_probe(cwd, python=python), tree_files(ROOT), finders=1)
