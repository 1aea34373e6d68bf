"""``dagger-gym``: train from the zoo, evaluate, plot, list, export (as rl-baselines3-zoo does).

Examples::

    dagger-gym train --algo dagger --env CartPole-v1
    dagger-gym train --algo bc --env Pendulum-v1 --hyperparams rollout_steps=1000 --seed 3
    dagger-gym eval --algo dagger --env CartPole-v1 --model logs/dagger/CartPole-v1_1
    dagger-gym plot logs/dagger/CartPole-v1_1 logs/bc/CartPole-v1_1 --output curves.png
    dagger-gym play --env DaggerGym/Kart-v0 --algo hg-dagger --rounds 5
    dagger-gym list
    dagger-gym export logs/dagger/CartPole-v1_1 --format minari
    dagger-gym data ocr letter.data -o ocr_letters.npz

A mistake in the command (an unknown name, a value that does not parse, a run folder of another
algorithm) is reported on one line, with exit code 2, as argparse reports its own.
"""

from __future__ import annotations

import argparse
import sys
import warnings
import zipfile
from pathlib import Path
from typing import Any

from dagger_gym.play import add_play_arguments
from dagger_gym.runs import (
    RunError,
    check_env_id,
    make_run,
    next_run_dir,
    read_run_config,
    trainer_class,
    write_run_files,
)
from dagger_gym.zoo import ZooError

# make_run is re-exported for scripts written when it lived here (benchmarks/figure12_*.py).
__all__ = ["build_parser", "main", "make_run"]

_FLAG_KEYS = {
    "seed": "--seed",
    "n_timesteps": "--n-timesteps",
    "env": "--env",
    "env_id": "--env",
    "algo": "--algo",
    "variant": "--variant",
    "verbose": "--verbose",
    "conf": "--conf",
    "conf_file": "--conf",
    "log_folder": "--log-folder",
    "checkpoint_dir": "--log-folder",
    "threads": "--threads",
    "progress_bar": "--progress-bar",
}
"""Keys ``--hyperparams`` must not set: the command line's flags (or the run folder) set them."""


class CommandError(Exception):
    """A mistake in the command line, reported on one line with exit code 2."""


def _int_at_least(minimum: int) -> Any:
    """An argparse type: an integer of at least ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected an integer >= {minimum}, got {text!r}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {value}")
        return value

    return parse


_positive_int = _int_at_least(1)
_non_negative_int = _int_at_least(0)


def _overrides(pairs: list[str]) -> dict[str, Any]:
    from dagger_gym.zoo import parse_overrides

    overrides = parse_overrides(pairs)
    for key in overrides:
        if key in _FLAG_KEYS:
            flag = _FLAG_KEYS[key]
            raise CommandError(
                f"--hyperparams cannot set {key!r}: the command line sets it; use {flag} instead."
            )
    return overrides


def train(args: argparse.Namespace) -> Path:
    """Train ``args.algo`` on ``args.env`` from the zoo and write the run folder."""
    import torch
    from stable_baselines3.common.logger import configure

    from dagger_gym.plotting import plot_runs

    overrides = _overrides(args.hyperparams or [])
    if args.n_timesteps is not None:
        overrides["n_timesteps"] = args.n_timesteps
    if args.threads:
        torch.set_num_threads(args.threads)
    for flag in ("collector", "num_workers", "envs_per_worker", "ray_address"):
        if getattr(args, flag) is not None:
            overrides[flag] = getattr(args, flag)
    run_dir = next_run_dir(args.log_folder, args.algo, args.env, args.variant)
    model, n_timesteps, resolved = make_run(
        args.algo,
        args.env,
        args.variant,
        overrides,
        args.seed,
        args.verbose,
        args.conf,
        checkpoint_dir=run_dir,
    )
    resolved.update(
        {"seed": args.seed, "algo": args.algo, "env": args.env, "variant": args.variant}
    )
    write_run_files(run_dir, resolved, ["dagger-gym", *args.argv])
    model.set_logger(configure(str(run_dir), ["stdout", "csv", "tensorboard"]))
    model.learn(n_timesteps, progress_bar=args.progress_bar)
    model.save(run_dir / "model.zip")
    model.save_dataset(run_dir / "dataset.npz")
    metric = (
        "eval/char_accuracy"
        if _has_column(run_dir, "eval/char_accuracy")
        else model.learning_curve_metric
    )
    plot_runs([run_dir], run_dir / "learning_curve.png", metric, names=[args.algo], title=args.env)
    print(f"Run written to {run_dir}")
    return run_dir


def play(args: argparse.Namespace) -> Path:
    """Play rounds with the human as the expert (:mod:`dagger_gym.play`); write the run folder."""
    from dagger_gym.play import run_play

    return run_play(args, _overrides(args.hyperparams or []))


def _has_column(run_dir: Path, column: str) -> bool:
    with open(run_dir / "progress.csv", encoding="utf-8") as handle:
        return column in handle.readline().strip().split(",")


def _check_same_run(run_dir: Path, config: dict[str, Any], algo: str, env_id: str) -> None:
    trained = {"--algo": config.get("algo"), "--env": config.get("env")}
    given = {"--algo": algo, "--env": env_id}
    wrong = [flag for flag in trained if trained[flag] is not None and trained[flag] != given[flag]]
    if wrong:
        was = " ".join(f"{flag} {trained[flag]}" for flag in trained if trained[flag] is not None)
        gave = " ".join(f"{flag} {given[flag]}" for flag in wrong)
        raise CommandError(f"{run_dir} was trained with {was}, not {gave}; pass {was}.")


def _load_model(trainer: Any, path: Path) -> Any:
    try:
        return trainer.load(path)
    except (ValueError, EOFError, zipfile.BadZipFile) as error:
        # A damaged or foreign file: SB3 and dagger-gym's checks raise ValueError subclasses.
        message = str(error).replace("\n", " ")
        raise CommandError(f"cannot load the model {path}: {message}") from error


def evaluate(args: argparse.Namespace) -> tuple[float, float]:
    """Evaluate a saved model on its task; prints and returns the mean and std of the return."""
    import gymnasium as gym
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    trainer = trainer_class(args.algo)
    check_env_id(args.env)
    path = Path(args.model)
    # A model.zip inside a run folder is checked against that run; elsewhere there is no record.
    in_run = (path.parent / "command.txt").is_file() and (path.parent / "config.yml").is_file()
    run_dir = path if path.is_dir() else path.parent if in_run else None
    config = read_run_config(run_dir) if run_dir is not None else {}
    if run_dir is not None and config:
        _check_same_run(run_dir, config, args.algo, args.env)
    # The run's evaluation setting (held-out folds) over its training one.
    env_kwargs = {**(config.get("env_kwargs") or {}), **(config.get("eval_env_kwargs") or {})}
    if path.is_dir():
        path = path / "model.zip"
    if not path.is_file():
        raise CommandError(f"no model at {path}; give a run folder or a model.zip.")
    model = _load_model(trainer, path)
    try:
        env = Monitor(gym.make(args.env, **env_kwargs))
    except (FileNotFoundError, TypeError, ValueError) as error:  # the task's data, its arguments
        raise CommandError(f"cannot make {args.env} with {env_kwargs}: {error}") from error
    trained_shape = getattr(model.observation_space, "shape", None)
    if trained_shape != env.observation_space.shape:
        raise CommandError(
            f"the model {path} sees observations of shape {trained_shape}, but {args.env} gives "
            f"{env.observation_space.shape}: evaluate it on the task it was trained on."
        )
    env.reset(seed=args.seed)
    mean, std = evaluate_policy(model, env, n_eval_episodes=args.n_episodes, deterministic=True)
    print(
        f"{args.algo} on {args.env}: mean return {mean:.2f} +/- {std:.2f} "
        f"over {args.n_episodes} episodes"
    )
    return float(mean), float(std)


def plot(args: argparse.Namespace) -> Path:
    """Plot several runs together (one line each) against expert labels."""
    from dagger_gym.plotting import plot_runs

    names = args.names.split(",") if args.names else [_run_name(Path(r)) for r in args.runs]
    if len(names) != len(args.runs):
        raise CommandError(
            f"--names gives {len(names)} name(s) for {len(args.runs)} run(s): give one per run, "
            "comma-separated, or leave --names out."
        )
    try:
        output = plot_runs(args.runs, args.output, args.metric, names=names, title=args.title)
    except FileNotFoundError as error:
        raise CommandError(str(error)) from error
    except KeyError as error:
        raise CommandError(str(error.args[0])) from error
    print(f"Wrote {output}")
    return output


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
    return path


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
    dataset_id = args.dataset_id or _default_dataset_id(env_id, config)
    algorithm = f"dagger-gym {config.get('algo', 'run')} ({run_dir.name})"
    try:
        with warnings.catch_warnings():
            # Minari asks for an author and a code permalink, which a run folder cannot know.
            warnings.filterwarnings("ignore", message=r".*is set to None", category=UserWarning)
            dataset.to_minari(dataset_id, env_id=env_id, algorithm_name=algorithm)
    except ImportError as error:
        raise CommandError(f"{error} (Minari export needs `pip install minari`).") from error
    except ValueError as error:
        raise CommandError(f"cannot export {dataset_path} as {dataset_id!r}: {error}") from error
    print(f"Exported {dataset_path} ({len(dataset)} samples) as the Minari dataset {dataset_id}")
    return dataset_id


def _default_dataset_id(env_id: str, config: dict[str, Any]) -> str:
    env_name = env_id.split(":", 1)[-1]
    variant = f"-{config['variant']}" if config.get("variant") else ""
    return f"dagger_gym/{env_name}/{config.get('algo', 'run')}{variant}-v0"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``dagger-gym``."""
    parser = argparse.ArgumentParser(prog="dagger-gym", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)

    train_parser = commands.add_parser("train", help="train an algorithm on a task from the zoo")
    train_parser.add_argument("--algo", required=True, help="algorithm (see `dagger-gym list`)")
    train_parser.add_argument("--env", required=True, help="env id, e.g. CartPole-v1")
    train_parser.add_argument("--conf", help="a YAML file to use instead of zoo/<algo>.yml")
    train_parser.add_argument("--variant", help="a named zoo variant (the key ENV_ID@VARIANT)")
    train_parser.add_argument(
        "--hyperparams", nargs="*", metavar="KEY=VALUE", help="override zoo hyperparameters"
    )
    train_parser.add_argument("--seed", type=int, default=0)
    train_parser.add_argument(
        "--n-timesteps", type=_positive_int, help="env steps to collect (zoo default)"
    )
    train_parser.add_argument("--log-folder", default="logs", help="where run folders go")
    train_parser.add_argument(
        "--threads", type=_non_negative_int, default=1, help="torch threads (0: torch's default)"
    )
    train_parser.add_argument("--verbose", type=int, default=1)
    train_parser.add_argument("--progress-bar", action="store_true")
    train_parser.add_argument(
        "--collector",
        choices=["local", "ray"],
        help="where rounds are collected: this machine (default) or Ray workers",
    )
    train_parser.add_argument(
        "--ray-address", help="the Ray cluster to attach to ('auto': the one `ray start` runs)"
    )
    train_parser.add_argument("--num-workers", type=_positive_int, help="Ray workers")
    train_parser.add_argument("--envs-per-worker", type=_positive_int, help="envs per Ray worker")
    train_parser.set_defaults(handler=train)

    eval_parser = commands.add_parser("eval", help="evaluate a saved model")
    eval_parser.add_argument("--algo", required=True)
    eval_parser.add_argument("--env", required=True)
    eval_parser.add_argument("--model", required=True, help="a run folder or a model.zip")
    eval_parser.add_argument("--n-episodes", type=_positive_int, default=20)
    eval_parser.add_argument("--seed", type=int, default=0)
    eval_parser.set_defaults(handler=evaluate)

    plot_parser = commands.add_parser("plot", help="plot runs against expert labels")
    plot_parser.add_argument("runs", nargs="+", help="run folders")
    plot_parser.add_argument("--output", default="learning_curves.png")
    plot_parser.add_argument("--metric", default="eval/mean_reward")
    plot_parser.add_argument("--names", help="comma-separated legend names, one per run")
    plot_parser.add_argument("--title")
    plot_parser.set_defaults(handler=plot)

    play_parser = commands.add_parser("play", help="be the expert: label with the keyboard")
    add_play_arguments(play_parser)
    play_parser.set_defaults(handler=play)

    list_parser = commands.add_parser("list", help="list algorithms, zoo entries and tasks")
    list_parser.set_defaults(handler=list_tasks)

    export_parser = commands.add_parser("export", help="export a run's dataset (Minari)")
    export_parser.add_argument("run", help="a run folder (holding dataset.npz and config.yml)")
    export_parser.add_argument("--format", choices=["minari"], default="minari")
    export_parser.add_argument(
        "--dataset-id", help="the Minari id (default: dagger_gym/<env>/<algo>-v0)"
    )
    export_parser.set_defaults(handler=export)

    data_parser = commands.add_parser("data", help="prepare the data of dagger-gym's tasks")
    sources = data_parser.add_subparsers(dest="data_set", required=True)
    ocr_parser = sources.add_parser(
        "ocr", help="convert the OCR handwriting data (letter.data) to ocr_letters.npz"
    )
    ocr_parser.add_argument("source", help="letter.data (Taskar, Guestrin & Koller, 2003)")
    ocr_parser.add_argument("-o", "--output", default="ocr_letters.npz", help="the .npz to write")
    ocr_parser.set_defaults(handler=convert_ocr)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``dagger-gym`` command.

    Returns:
        0 on success, 2 for a mistake in the command (printed on one line to stderr).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    try:
        args.handler(args)
    except (CommandError, RunError, ZooError) as error:
        message = " ".join(str(error).split())
        print(f"dagger-gym {args.command}: error: {message}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
