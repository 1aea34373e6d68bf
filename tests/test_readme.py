"""The README's code runs as written, or at least parses against the code it describes.

Every fenced ``python`` and ``bash`` block is classified below: run in the default suite (the
cheap ones; the README keeps its examples cheap), run only with ``-m slow``, or checked without
running (an install into a new venv, a cluster of machines, data the user brings). Whatever is
not run is still checked on every run of the suite: each ``dagger-gym`` command (in a block or
an inline span) parses with the real parser and names a known algorithm, task, variant and
hyperparameters; each benchmark script exists and declares the flags used; each import
resolves, from a temporary folder and from the checkout root; each trainer call uses real
arguments; each run folder a block reads is made by a command earlier in that block. A new
block is run by default, so its cost shows here.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import io
import os
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest
from readme_blocks import (
    ROOT,
    Block,
    blocks,
    calls,
    import_statements,
    imports,
    inline_commands,
    letter_data,
    readme_text,
    run_paths,
    script_options,
    shell_commands,
    string_constants,
)

STATIC = {
    "pip install": "installs the package into a new virtual environment",
    "ray start": "starts a Ray cluster over several machines",
    "/path/to/ocr_letters.npz": "needs the OCR data of Taskar et al., which the user brings",
}
"""A block holding one of these is checked, never run (why)."""
SLOW = {'collector="ray"': "starts Ray workers and collects 6,000 labels of the platformer"}
"""A block holding one of these runs only with ``-m slow`` (why)."""
PROGRAMS = {"dagger-gym", "python", "python3", "pip", "pytest", "ray", "export", "."}
"""The programs a README block may call; another one needs a check here first."""
USER_FILES = {"letter.data": letter_data}
"""Files a block reads that the user brings (the README says where from): written for the run."""

BLOCKS = [block for block in blocks() if block.language in ("python", "bash")]
BASH = [block for block in BLOCKS if block.language == "bash"]
PYTHON = [block for block in BLOCKS if block.language == "python"]


def kind(block: Block) -> str:
    """``"static"``, ``"slow"`` or ``"run"`` (the default suite runs it)."""
    if any(marker in block.text for marker in STATIC):
        return "static"
    return "slow" if any(marker in block.text for marker in SLOW) else "run"


def block_params(chosen: list[Block], *kinds: str) -> list[object]:
    marks = {"slow": [pytest.mark.slow]}
    return [
        pytest.param(block, id=f"line{block.line}", marks=marks.get(kind(block), []))
        for block in chosen
        if kind(block) in kinds
    ]


def environment(tmp_path: Path) -> dict[str, str]:
    """A user's environment: headless pygame and MuJoCo, Minari's datasets under ``tmp_path``."""
    venv_bin = str(Path(sys.executable).parent)
    return {
        **os.environ,
        "PATH": f"{venv_bin}{os.pathsep}{os.environ.get('PATH', '')}",
        "SDL_VIDEODRIVER": "dummy",
        "SDL_AUDIODRIVER": "dummy",
        "MUJOCO_GL": "egl",
        "MINARI_DATASETS_PATH": str(tmp_path / "minari"),
        "PYGAME_HIDE_SUPPORT_PROMPT": "1",
        # One thread, as tests/conftest.py sets for this process: on a shared machine torch's
        # threads contend for the cores, and small networks then run several times slower.
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
    }


def package_extras() -> set[str]:
    """The extras the installed dagger-gym declares (pyproject.toml's optional dependencies)."""
    return set(metadata.metadata("dagger-gym").get_all("Provides-Extra") or [])


def provide_user_files(block: Block, folder: Path) -> None:
    for name, make in USER_FILES.items():
        if name in block.text:
            (folder / name).write_text(make(), encoding="utf-8")


# --- what every block and command is checked for (no run) -----------------------------------


def test_every_block_is_python_or_bash_and_classified() -> None:
    others = [block.name for block in blocks() if block.language not in ("python", "bash")]
    assert not others, f"give these blocks a language this test knows: {others}"
    assert PYTHON and BASH
    for block in BLOCKS:  # every block is compiled or split into commands
        if block.language == "python":
            compile(block.text, block.name, "exec")
        else:
            assert shell_commands(block.text), block.name


def check_dagger_gym(argv: list[str], where: str) -> None:
    """``dagger-gym ARGV`` parses, and names what exists: algorithm, task, variant, keys."""
    from dagger_gym.cli import build_parser
    from dagger_gym.cli.common import parse_hyperparams
    from dagger_gym.runs import check_env_id, trainer_class
    from dagger_gym.zoo import load_hyperparams

    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr):
            args = build_parser().parse_args(argv)
    except SystemExit:
        pytest.fail(f"{where}: `dagger-gym {' '.join(argv)}` does not parse: {stderr.getvalue()}")
    if args.command in ("train", "play"):
        trainer = trainer_class(args.algo)
        check_env_id(args.env)
        overrides = parse_hyperparams(args.hyperparams or [])
        load_hyperparams(args.algo, args.env, trainer, args.conf, overrides, args.variant)
    elif args.command == "eval":
        if args.algo:
            trainer_class(args.algo)
        if args.env:
            check_env_id(args.env)


def check_benchmark(argv: list[str], where: str) -> None:
    """``python benchmarks/X.py ARGS``: the script exists (from the root) and has the flags."""
    script = ROOT / argv[0]
    assert script.is_file(), f"{where}: no {argv[0]} in the checkout"
    options = script_options(script)
    used = {word.split("=", 1)[0] for word in argv[1:] if word.startswith("-")}
    assert used <= options, f"{where}: {argv[0]} has no {sorted(used - options)}"


def check_pip_install(argv: list[str], where: str) -> None:
    """``pip install .`` / ``".[test]"`` name the checkout root and extras that exist."""
    extras = package_extras()
    for target in argv:
        if target.startswith("-") or "==" in target or ">=" in target:
            continue
        path, _, rest = target.partition("[")
        assert (ROOT / path / "pyproject.toml").is_file(), f"{where}: pip installs {target}"
        for extra in filter(None, rest.rstrip("]").split(",")):
            assert extra in extras, f"{where}: pyproject.toml has no extra [{extra}]"


@pytest.mark.parametrize("block", BASH, ids=[f"line{block.line}" for block in BASH])
def test_bash_block_commands_exist_and_parse(block: Block) -> None:
    for command in shell_commands(block.text):
        program, args = command[0], command[1:]
        assert program in PROGRAMS, f"{block.name}: teach this test to check `{program}`"
        if program == "dagger-gym":
            check_dagger_gym(args, block.name)
        elif program in ("python", "python3") and args[:1] != ["-m"]:
            check_benchmark(args, block.name)
        elif program == "pip":
            assert args[0] == "install", block.name
            check_pip_install(args[1:], block.name)


def test_inline_commands_parse() -> None:
    checked = 0
    for span in inline_commands():
        words = [word for word in span.split() if "=" not in word or word.startswith("-")]
        while words and re.match(r"^[A-Z_]+=", words[0]):
            words.pop(0)
        if words[0] == "dagger-gym" and (len(words) >= 3 or words[1:] == ["list"]):
            check_dagger_gym(words[1:], f"README.md `{span}`")
            checked += 1
        elif words[0] == "python" and "NAME" not in words[1]:
            check_benchmark(words[1:], f"README.md `{span}`")
            checked += 1
    assert checked >= 10, "the README's inline commands were not found"


def test_extras_the_readme_names_exist() -> None:
    extras = package_extras()
    named = set(re.findall(r"dagger-gym\[([\w-]+)\]", readme_text()))
    assert named and named <= extras, sorted(named - extras)
    assert {"human", "ray", "mujoco", "highway", "minari"} <= named


@pytest.mark.parametrize("block", BASH, ids=[f"line{block.line}" for block in BASH])
def test_run_folders_a_block_reads_are_made_earlier_in_it(block: Block) -> None:
    """``logs/<algo>/<env>_<n>`` is the n-th ``train`` of that algorithm and task in the block."""
    from dagger_gym.cli import build_parser
    from dagger_gym.runs import next_run_dir

    made: dict[tuple[str, str], int] = {}
    for command in shell_commands(block.text):
        if command[0] != "dagger-gym":
            continue
        args = build_parser().parse_args(command[1:])
        if args.command in ("train", "play") and args.log_folder == "logs":
            stem = next_run_dir("logs", args.algo, args.env, args.variant).name.rsplit("_", 1)[0]
            made[args.algo, stem] = made.get((args.algo, stem), 0) + 1
            continue
        for algo, stem, number in run_paths(" ".join(command)):
            assert made.get((algo, stem), 0) >= number, (
                f"{block.name}: `{' '.join(command)}` reads logs/{algo}/{stem}_{number}, which "
                f"no earlier command of the block makes (add `dagger-gym train --algo {algo} "
                "...` before it)"
            )


@pytest.mark.parametrize("block", PYTHON, ids=[f"line{block.line}" for block in PYTHON])
def test_python_block_names_exist(block: Block) -> None:
    """Imports resolve, trainer calls use real arguments, env ids are registered."""
    import gymnasium as gym

    import dagger_gym  # noqa: F401  (registers the ids checked below)
    from dagger_gym.trainers import ALGOS
    from dagger_gym.trainers.imitation.arguments import argument_names

    for module, name in imports(block.text):
        imported = importlib.import_module(module)
        if name is not None:
            assert hasattr(imported, name) or importlib.util.find_spec(f"{module}.{name}"), (
                f"{block.name}: {module} has no {name}"
            )
    trainers = {cls.__name__: cls for cls in ALGOS.values()}
    for callee, keywords in calls(block.text):
        if callee in trainers:
            unknown = set(keywords) - set(argument_names(trainers[callee]))
            assert not unknown, f"{block.name}: {callee} takes no {sorted(unknown)}"
    for text in string_constants(block.text):
        env_id = text.split(":", 1)[-1]
        if env_id.startswith("DaggerGym/"):
            gym.spec(env_id)


@pytest.mark.parametrize("where", ["tmp", "root"])
def test_python_blocks_import_from_a_new_folder_and_the_checkout_root(
    tmp_path: Path, where: str
) -> None:
    """What the blocks import works pasted in any folder, and in the checkout root."""
    source = "\n".join(import_statements(block.text) for block in PYTHON)
    result = subprocess.run(
        [sys.executable, "-c", source],
        cwd=tmp_path if where == "tmp" else ROOT,
        env=environment(tmp_path),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr[-3000:]


def test_task_ids_need_dagger_gym_imported_as_the_readme_says(tmp_path: Path) -> None:
    """Without ``import dagger_gym`` (or the ``dagger_gym:`` prefix) the ids are unknown."""
    assert "NamespaceNotFound" in readme_text()
    code = "import gymnasium as gym\ngym.make('DaggerGym/Kart-v0')\n"
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=environment(tmp_path),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 1 and "NamespaceNotFound" in result.stderr, result.stderr[-2000:]


# --- the blocks that run ---------------------------------------------------------------------


@pytest.mark.parametrize("block", block_params(PYTHON, "run", "slow"))
def test_python_block_runs_as_written(block: Block, tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-c", block.text],
        cwd=tmp_path,
        env=environment(tmp_path),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert result.returncode == 0, f"{block.name}:\n{result.stderr[-3000:]}"


@pytest.mark.parametrize("block", block_params(BASH, "run"))
def test_bash_block_runs_as_written(
    block: Block, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    """Each ``dagger-gym`` command of the block, in order, in a new folder (in this process)."""
    from dagger_gym.cli import main

    for key, value in environment(tmp_path).items():
        monkeypatch.setenv(key, value)
    monkeypatch.chdir(tmp_path)
    provide_user_files(block, tmp_path)
    for command in shell_commands(block.text):
        assert command[0] == "dagger-gym", f"{block.name}: run `{command[0]}` here too"
        code = main(command[1:])
        assert code == 0, f"{block.name}: `{' '.join(command)}`: {capsys.readouterr().err}"
    for algo, stem, number in run_paths(block.text):
        assert (tmp_path / "logs" / algo / f"{stem}_{number}" / "model.zip").is_file()


@pytest.mark.slow
@pytest.mark.parametrize("block", block_params(BASH, "run"))
def test_bash_block_runs_in_a_shell(block: Block, tmp_path: Path) -> None:
    """The block pasted into bash, as a user runs it (the console script, one process each)."""
    provide_user_files(block, tmp_path)
    result = subprocess.run(
        ["bash", "-e", "-o", "pipefail", "-c", block.text],
        cwd=tmp_path,
        env=environment(tmp_path),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert result.returncode == 0, f"{block.name}:\n{result.stderr[-3000:]}"
