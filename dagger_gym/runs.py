"""Run folders: a trainer built from the zoo, and the files that record how it was built.

``dagger-gym train`` and the benchmarks share this module (as rl-baselines3-zoo's
``ExperimentManager`` serves its ``train.py``). A run folder ``<log_folder>/<algo>/<env>_<n>/``
holds ``config.yml`` (the resolved hyperparameters, plus ``seed``, ``algo``, ``env`` and
``variant``), ``command.txt`` and ``versions.yml``, then whatever the trainer writes there
(``model.zip``, ``dataset.npz``, logs). A command that fails before its first round is saved
leaves no folder behind (:func:`removed_on_failure`), so that the next run gets the same
``_<n>``.
"""

from __future__ import annotations

import contextlib
import os
import platform
import re
import shlex
import shutil
from collections.abc import Iterator, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import yaml

from dagger_gym.naming import did_you_mean
from dagger_gym.zoo import yaml_problem

__all__ = [
    "RunError",
    "check_env_id",
    "check_log_folder",
    "make_run",
    "next_run_dir",
    "read_run_config",
    "removed_on_failure",
    "trainer_class",
    "versions",
    "write_run_files",
]

_VERSIONED_PACKAGES = ("dagger-gym", "gymnasium", "stable-baselines3", "torch", "numpy")

_SAVED_ROUND_FILES = ("model.zip", "dataset.npz")
"""A run folder holding one of these has a completed round (it can be resumed): it is kept."""


class RunError(ValueError):
    """An algorithm, task or hyperparameter that a run cannot be built from."""


def trainer_class(algo: str) -> type:
    """The trainer class registered as ``algo`` (``dagger``, ``bc``, ...).

    Raises:
        RunError: For an unknown name, naming the closest one.
    """
    from dagger_gym.trainers import ALGOS

    if algo not in ALGOS:
        hint = did_you_mean(algo, ALGOS)
        raise RunError(f"unknown algorithm {algo!r}.{hint} Known: {sorted(ALGOS)}.")
    return ALGOS[algo]


def check_env_id(env_id: str) -> None:
    """Check that ``env_id`` is registered with Gymnasium (dagger-gym's ids included).

    Raises:
        RunError: For an unknown id, naming the closest ones.
    """
    import gymnasium as gym

    import dagger_gym  # noqa: F401  (registers the DaggerGym ids)

    try:
        gym.spec(env_id)
    except gym.error.Error as error:
        hint = did_you_mean(env_id, gym.registry, n=3)
        raise RunError(f"unknown env id {env_id!r}.{hint} ({error})") from None


def check_log_folder(log_folder: str | os.PathLike[str]) -> Path:
    """Check that run folders can be made under ``log_folder`` (it is a folder, or can be one).

    Raises:
        RunError: If ``log_folder``, or the nearest part of it that exists, is not a folder.
    """
    folder = Path(log_folder)
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        problem = "is a file" if existing == folder else f"cannot be made: {existing} is a file"
        raise RunError(
            f"the log folder {folder} {problem}; pass a folder to hold the run folders (it is "
            "made if missing)."
        )
    return folder


def next_run_dir(
    log_folder: str | os.PathLike[str], algo: str, env_id: str, variant: str | None = None
) -> Path:
    """The first free ``<log_folder>/<algo>/<env>[@variant]_<n>`` (not created)."""
    base = Path(log_folder) / algo
    stem = env_id.replace("/", "-").replace(":", "-") + (f"@{variant}" if variant else "")
    index = 1
    while (base / f"{stem}_{index}").exists():
        index += 1
    return base / f"{stem}_{index}"


def versions() -> dict[str, str]:
    """The versions of Python and of the packages a run depends on."""
    found = {"python": platform.python_version()}
    for package in _VERSIONED_PACKAGES:
        try:
            found[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            found[package] = "not installed"
    return found


def write_run_files(
    run_dir: str | os.PathLike[str], config: dict[str, Any], command: Sequence[str]
) -> Path:
    """Create ``run_dir`` and write ``config.yml``, ``command.txt`` and ``versions.yml`` into it.

    Args:
        run_dir: The folder (must not exist yet: runs are never mixed).
        config: The resolved hyperparameters and run settings.
        command: The command line, program name first.

    Returns:
        The folder.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True)
    (run_dir / "config.yml").write_text(yaml.safe_dump(config, sort_keys=True))
    (run_dir / "command.txt").write_text(shlex.join(command) + "\n")
    (run_dir / "versions.yml").write_text(yaml.safe_dump(versions(), sort_keys=True))
    return run_dir


@contextlib.contextmanager
def removed_on_failure(run_dir: str | os.PathLike[str]) -> Iterator[Path]:
    """Remove ``run_dir``, and the folders made for it, if the block fails before a round is saved.

    A run folder with no ``model.zip`` or ``dataset.npz`` cannot be resumed or evaluated; left
    behind, it would only shift the next run to ``_<n+1>``. One with a saved round is kept (it
    resumes with ``resume``). A folder that existed before the block is never removed.

    Args:
        run_dir: The run folder the block creates (with :func:`write_run_files`).

    Yields:
        The folder.
    """
    run_dir = Path(run_dir)
    new = [run_dir, *(parent for parent in run_dir.parents if not parent.exists())]
    new = [folder for folder in new if not folder.exists()]
    try:
        yield run_dir
    except BaseException:
        if new and new[0] == run_dir and run_dir.is_dir():
            if not any((run_dir / name).exists() for name in _SAVED_ROUND_FILES):
                shutil.rmtree(run_dir, ignore_errors=True)
                for parent in new[1:]:
                    with contextlib.suppress(OSError):  # not empty: something else is there
                        parent.rmdir()
        raise


def read_run_config(run_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """What a run folder records about its run: ``config.yml``, else ``command.txt``'s flags.

    Args:
        run_dir: A run folder.

    Returns:
        The configuration (``algo``, ``env`` and the hyperparameters when ``config.yml`` exists;
        ``algo`` and ``env`` from ``command.txt`` otherwise); empty if neither file exists.

    Raises:
        RunError: If ``config.yml`` cannot be read or is not YAML, naming the line.
    """
    run_dir = Path(run_dir)
    config = run_dir / "config.yml"
    if config.is_file():
        try:
            content = yaml.safe_load(config.read_text(encoding="utf-8")) or {}
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as error:
            raise RunError(f"cannot read {config}: {yaml_problem(error)}") from None
        return dict(content) if isinstance(content, dict) else {}
    command = run_dir / "command.txt"
    if not command.is_file():
        return {}
    words = shlex.split(command.read_text(encoding="utf-8"))
    found: dict[str, Any] = {}
    for flag, key in (("--algo", "algo"), ("--env", "env")):
        for index, word in enumerate(words[:-1]):
            if word == flag:
                found[key] = words[index + 1]
        for word in words:
            if word.startswith(f"{flag}="):
                found[key] = word.split("=", 1)[1]
    return found


def make_run(
    algo: str,
    env_id: str,
    variant: str | None = None,
    overrides: dict[str, Any] | None = None,
    seed: int = 0,
    verbose: int = 0,
    conf_file: str | None = None,
    *,
    expert: Any = None,
    env_kwargs_update: dict[str, Any] | None = None,
    **trainer_kwargs: Any,
) -> tuple[Any, int, dict[str, Any]]:
    """Build a trainer from the zoo, as ``dagger-gym train`` (and ``play``) do.

    Args:
        algo: Algorithm name.
        env_id: The task.
        variant: A zoo variant (``ENV_ID@VARIANT``).
        overrides: Hyperparameters that win over the zoo's.
        seed: The seed.
        verbose: Verbosity of the trainer.
        conf_file: A YAML file to use instead of the shipped zoo file.
        expert: The expert (default: the one shipped for the task); ``play`` gives the human.
        env_kwargs_update: Env arguments added to the zoo's ``env_kwargs`` for this run only,
            not recorded in the resolved hyperparameters (``play``'s ``render_mode``).
        **trainer_kwargs: Extra constructor arguments (``checkpoint_dir``, ...).

    Returns:
        The trainer, the number of timesteps to learn, and the resolved hyperparameters.

    Raises:
        RunError: For an unknown algorithm or env id (naming the closest), or hyperparameters
            that the env or the trainer's constructor refuse (naming the keys involved).
        dagger_gym.zoo.ZooError: For unknown zoo keys, values of the wrong type, or variants.
    """
    from dagger_gym.zoo import load_hyperparams

    trainer = trainer_class(algo)
    check_env_id(env_id)
    params = load_hyperparams(algo, env_id, trainer, conf_file, overrides, variant)
    resolved = dict(params)
    where = f"{algo} on {env_id}" + (f" (variant {variant!r})" if variant else "")
    n_timesteps = _count(params.pop("n_timesteps", 10_000), "n_timesteps", where)
    n_envs = _count(params.pop("n_envs", 1), "n_envs", where)
    policy = params.pop("policy", "MlpPolicy")
    env_kwargs = params.pop("env_kwargs", None) or {}
    if not isinstance(env_kwargs, dict):
        raise RunError(f"env_kwargs of {where} must be a mapping, got {env_kwargs!r}.")
    env_kwargs = {**env_kwargs, **(env_kwargs_update or {})}
    _check_task_fits(trainer, algo, env_id, env_kwargs, conf_file)
    try:
        env, expert = _make_training_env(trainer, env_id, n_envs, env_kwargs, expert)
    except FileNotFoundError as error:  # the task's data (the OCR words) are not there
        raise RunError(str(error)) from error
    except (TypeError, ValueError) as error:
        message = f"env_kwargs={env_kwargs!r} of {where} do not fit {env_id}: {error}"
        raise RunError(message) from error
    try:
        leading = (policy, env) if getattr(trainer, "takes_policy", True) else (env,)
        model = trainer(
            *leading, expert=expert, seed=seed, verbose=verbose, **params, **trainer_kwargs
        )
    except (TypeError, ValueError) as error:
        # The constructor's own checks (types, ranges) are the authority; say which keys they hit.
        env.close()
        message = _constructor_message(error, {"policy": policy, **params}, trainer, where)
        raise RunError(message) from error
    return model, n_timesteps, resolved


def _check_task_fits(
    trainer: type, algo: str, env_id: str, env_kwargs: dict[str, Any], conf_file: str | None
) -> None:
    """Refuse a task the model-based trainers cannot learn, naming the tasks they can.

    System identification needs a control task (known targets ``target(t)`` and a
    ``horizon``); optimistic exploration a finite MDP (Discrete states and actions). Without
    this check the trainer would first refuse the task's shipped expert, which says nothing
    about the task.
    """
    import gymnasium as gym

    from dagger_gym.trainers import OptimisticSysID, SysIDAlgorithm

    if issubclass(trainer, OptimisticSysID):
        needs = "a finite MDP (Discrete states and actions), which optimistic exploration learns"
    elif issubclass(trainer, SysIDAlgorithm):
        needs = "a control task with known targets (target(t), horizon) for system identification"
    else:
        return
    try:
        env = gym.make(env_id, **env_kwargs)
    except Exception:  # the run's own env building reports it, with its fix
        return
    try:
        task = env.unwrapped
        if issubclass(trainer, OptimisticSysID):
            spaces = (env.observation_space, env.action_space)
            fits = all(isinstance(space, gym.spaces.Discrete) for space in spaces)
        else:
            fits = hasattr(task, "target") and hasattr(task, "horizon")
    finally:
        env.close()
    if not fits:
        raise RunError(f"{env_id} is not {needs}; {algo} runs on {_zoo_tasks(algo, conf_file)}.")


def _zoo_tasks(algo: str, conf_file: str | None) -> str:
    """The env ids the zoo file of ``algo`` (or ``conf_file``) has entries for, in words."""
    from dagger_gym.zoo import read_zoo

    ids = [str(key).split("@", 1)[0] for key in read_zoo(algo, conf_file) if key != "default"]
    file = conf_file or f"zoo/{algo}.yml"
    if not ids:
        return f"the tasks its zoo file {file} lists (none yet)"
    return f"{', '.join(dict.fromkeys(ids))} (the tasks of {file})"


def _count(value: Any, key: str, where: str) -> int:
    # YAML gives !!float 1e4 for n_timesteps; a whole float is a count, anything else is not.
    whole = (isinstance(value, int) and not isinstance(value, bool)) or (
        isinstance(value, float) and value.is_integer()
    )
    if not whole or int(value) < 1:
        raise RunError(f"{key} of {where} must be a whole number >= 1, got {value!r}.")
    return int(value)


def _constructor_message(
    error: Exception, params: dict[str, Any], trainer: type, where: str
) -> str:
    message = str(error).replace("\n", " ")
    # Messages name an argument as written (steps_per_round) or in words (beta schedule).
    named = [
        key
        for key in params
        if re.search(rf"\b({re.escape(key)}|{re.escape(key.replace('_', ' '))})\b", message)
    ]
    if not named:
        return f"the hyperparameters of {where} do not fit {trainer.__name__}: {message}"
    keys = ", ".join(f"{key}={params[key]!r}" for key in named)
    verb = "does" if len(named) == 1 else "do"
    return f"{keys} ({where}) {verb} not fit {trainer.__name__}: {message}"


def _make_training_env(
    trainer: Any, env_id: str, n_envs: int, env_kwargs: dict[str, Any], expert: Any = None
) -> tuple[Any, Any]:
    from dagger_gym.trainers.imitation.training_env import prepare_training_env

    return prepare_training_env(env_id, expert, trainer.wrap_training_env, n_envs, env_kwargs)
