"""The commands that read what exists: ``eval``, ``plot``, ``list``, ``export``, ``data ocr``."""

from __future__ import annotations

import argparse
import warnings
import zipfile
from pathlib import Path
from typing import Any, cast

from dagger_gym.cli.common import CommandError, one_line
from dagger_gym.extras import require_extra
from dagger_gym.runs import check_env_id, read_run_config, trainer_class

__all__ = ["convert_ocr", "evaluate", "export", "list_tasks", "plot"]


def evaluate(args: argparse.Namespace) -> tuple[float, float]:
    """Evaluate a saved model on its task; prints and returns the mean and std of the return.

    ``--algo`` and ``--env`` default to what the run folder records (``config.yml``, else
    ``command.txt``); given, they must match it.
    """
    import gymnasium as gym
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    path = Path(args.model)
    if not path.exists():
        raise CommandError(f"no run folder or model at {path}; give a run folder or a model.zip.")
    # A model.zip inside a run folder is checked against that run; elsewhere there is no record.
    in_run = (path.parent / "command.txt").is_file() and (path.parent / "config.yml").is_file()
    run_dir = path if path.is_dir() else path.parent if in_run else None
    config = read_run_config(run_dir) if run_dir is not None else {}
    algo, env_id = args.algo or config.get("algo"), args.env or config.get("env")
    missing = [flag for flag, value in (("--algo", algo), ("--env", env_id)) if not value]
    if missing:
        flags = " and ".join(missing)
        raise CommandError(
            f"{path} does not record its {flags} (a run folder of `dagger-gym train` does, in "
            f"config.yml): pass {flags}."
        )
    trainer = trainer_class(str(algo))
    check_env_id(str(env_id))
    if run_dir is not None and config:
        _check_same_run(run_dir, config, str(algo), str(env_id))
    # The run's evaluation setting (held-out folds) over its training one.
    env_kwargs = {**(config.get("env_kwargs") or {}), **(config.get("eval_env_kwargs") or {})}
    if path.is_dir():
        path = path / "model.zip"
    if not path.is_file():
        raise CommandError(f"no model at {path}; give a run folder or a model.zip.")
    model = _load_model(trainer, path)
    try:
        env = Monitor(gym.make(str(env_id), **env_kwargs))
    except (FileNotFoundError, TypeError, ValueError) as error:  # the task's data, its arguments
        raise CommandError(f"cannot make {env_id} with {env_kwargs}: {error}") from error
    trained_shape = getattr(model.observation_space, "shape", None)
    if trained_shape != env.observation_space.shape:
        raise CommandError(
            f"the model {path} sees observations of shape {trained_shape}, but {env_id} gives "
            f"{env.observation_space.shape}: evaluate it on the task it was trained on."
        )
    env.reset(seed=args.seed)
    # With return_episode_rewards=False (the default), two floats.
    mean, std = cast(
        tuple[float, float],
        evaluate_policy(model, env, n_eval_episodes=args.n_episodes, deterministic=True),
    )
    print(
        f"{algo} on {env_id}: mean return {mean:.2f} +/- {std:.2f} over {args.n_episodes} episodes"
    )
    return float(mean), float(std)


def _check_same_run(run_dir: Path, config: dict[str, Any], algo: str, env_id: str) -> None:
    trained = {"--algo": config.get("algo"), "--env": config.get("env")}
    given = {"--algo": algo, "--env": env_id}
    wrong = [flag for flag in trained if trained[flag] is not None and trained[flag] != given[flag]]
    if wrong:
        was = " ".join(f"{flag} {trained[flag]}" for flag in trained if trained[flag] is not None)
        gave = " ".join(f"{flag} {given[flag]}" for flag in wrong)
        raise CommandError(
            f"{run_dir} was trained with {was}, not {gave}; pass {was} (or leave them out)."
        )


def _load_model(trainer: Any, path: Path) -> Any:
    try:
        return trainer.load(path)
    except (ValueError, EOFError, zipfile.BadZipFile) as error:
        # A damaged or foreign file: SB3 and dagger-gym's checks raise ValueError subclasses.
        raise CommandError(f"cannot load the model {path}: {one_line(error)}") from error


def plot(args: argparse.Namespace) -> Path:
    """Plot several runs together (one line each) against expert labels."""
    from dagger_gym.plotting import plot_output, plot_runs

    names = args.names.split(",") if args.names else [_run_name(Path(r)) for r in args.runs]
    if len(names) != len(args.runs):
        raise CommandError(
            f"--names gives {len(names)} name(s) for {len(args.runs)} run(s): give one per run, "
            "comma-separated, or leave --names out."
        )
    try:
        output = plot_output(args.output)
    except ValueError as error:
        raise CommandError(f"--output {args.output}: {error}") from error
    for run in args.runs:
        _check_metric(Path(run), args.metric)
    try:
        written = plot_runs(args.runs, output, args.metric, names=names, title=args.title, x=args.x)
    except FileNotFoundError as error:
        raise CommandError(str(error)) from error
    except KeyError as error:
        raise CommandError(str(error.args[0])) from error
    print(f"Wrote {written}")
    return written


def _check_metric(run_dir: Path, metric: str) -> None:
    """Refuse a run whose ``progress.csv`` has no ``metric`` column, naming those it has."""
    from dagger_gym.plotting import progress_columns

    columns = progress_columns(run_dir)
    if not columns or metric in columns:
        return  # no progress.csv: plot_runs names the file it looked for
    config = read_run_config(run_dir) if run_dir.is_dir() else {}
    why = ""
    if metric.startswith("eval/") and config.get("n_eval_episodes") == 0:
        why = " (it was trained with n_eval_episodes=0, without evaluation)"
    raise CommandError(
        f"{run_dir} has no column {metric!r}{why}; pass --metric one of its columns: "
        f"{', '.join(sorted(columns))}."
    )


def _run_name(run_dir: Path) -> str:
    config = read_run_config(run_dir)
    return f"{config.get('algo', run_dir.parent.name)} ({run_dir.name})" if config else run_dir.name


def list_tasks(args: argparse.Namespace) -> None:
    """Print the algorithms, the zoo's env ids per algorithm, and every task with an expert."""
    from dagger_gym.experts import shipped_experts
    from dagger_gym.trainers import ALGOS
    from dagger_gym.zoo import available_algos, read_zoo

    print("algorithms:", ", ".join(sorted(ALGOS)))
    for algo in available_algos():
        ids = [key for key in read_zoo(algo) if key != "default"]
        print(f"zoo/{algo}.yml:", ", ".join(ids))
    print("tasks with an expert:")
    for env_id, description in shipped_experts().items():
        print(f"  {env_id}: {description}")


def convert_ocr(args: argparse.Namespace) -> Path:
    """Convert ``letter.data`` into the ``ocr_letters.npz`` the handwriting env reads."""
    from dagger_gym.envs.handwriting.corpus import (
        ENV_VAR,
        OCR_CONTENT_SHA256,
        content_digest,
        convert_letter_data,
    )

    try:
        path, data = convert_letter_data(args.source, args.output)
    except (FileNotFoundError, ValueError) as error:
        raise CommandError(str(error)) from error
    folds = sorted(set(data.folds.tolist()))
    print(f"Wrote {path}: {data.n_words} words, {data.n_chars} characters, folds {folds}.")
    if content_digest(data) == OCR_CONTENT_SHA256:
        print("Its arrays are the reference data's (the handwriting env accepts the file).")
    else:
        print(
            "Its arrays differ from the reference data's: read it with "
            "dagger_gym.envs.handwriting.corpus.load_ocr(path, verify_checksum=False)."
        )
    print(f"Use it with: export {ENV_VAR}={path.resolve()}")
    return Path(path)


def export(args: argparse.Namespace) -> str:
    """Export a run folder's aggregated dataset (``dataset.npz``) as a Minari dataset."""
    from dagger_gym.data import AggregatedDataset

    run_dir = Path(args.run)
    dataset_path = run_dir / "dataset.npz"
    if not dataset_path.is_file():
        raise CommandError(f"no dataset.npz in {run_dir}: give a run folder of `dagger-gym train`.")
    config = read_run_config(run_dir)
    env_id = config.get("env")
    if not env_id:
        raise CommandError(f"{run_dir} has no config.yml or command.txt naming its env.")
    try:
        dataset = AggregatedDataset.load(dataset_path)
    except (ValueError, EOFError, zipfile.BadZipFile) as error:
        raise CommandError(f"cannot read {dataset_path}: {error}") from error
    require_extra("minari", "dagger-gym export --format minari")
    dataset_id = args.dataset_id or _default_dataset_id(env_id, config)
    algorithm = f"dagger-gym {config.get('algo', 'run')} ({run_dir.name})"
    try:
        with warnings.catch_warnings():
            # Minari asks for an author and a code permalink, which a run folder cannot know.
            warnings.filterwarnings("ignore", message=r".*is set to None", category=UserWarning)
            dataset.to_minari(dataset_id, env_id=env_id, algorithm_name=algorithm)
    except ImportError as error:  # names the [minari] extra
        raise CommandError(one_line(error)) from error
    except ValueError as error:
        raise CommandError(f"cannot export {dataset_path} as {dataset_id!r}: {error}") from error
    print(f"Exported {dataset_path} ({len(dataset)} samples) as the Minari dataset {dataset_id}")
    return str(dataset_id)


def _default_dataset_id(env_id: str, config: dict[str, Any]) -> str:
    env_name = env_id.split(":", 1)[-1]
    variant = f"-{config['variant']}" if config.get("variant") else ""
    return f"dagger_gym/{env_name}/{config.get('algo', 'run')}{variant}-v0"
