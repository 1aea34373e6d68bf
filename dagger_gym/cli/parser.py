"""The argument parser of ``dagger-gym``: one sub-command per handler."""

from __future__ import annotations

import argparse

from dagger_gym.cli.common import int_at_least
from dagger_gym.cli.results import convert_ocr, evaluate, export, list_tasks, plot
from dagger_gym.cli.training import play, train
from dagger_gym.play import add_play_arguments
from dagger_gym.plotting import DEFAULT_NAME

__all__ = ["DESCRIPTION", "build_parser"]

DESCRIPTION = "Train from the zoo, evaluate, plot, list, export (as rl-baselines3-zoo does)."

_positive_int = int_at_least(1)
_non_negative_int = int_at_least(0)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``dagger-gym``."""
    parser = argparse.ArgumentParser(prog="dagger-gym", description=DESCRIPTION)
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
        help="where rounds are collected: this machine (default) or Ray workers (the [ray] "
        'extra: pip install "dagger-gym[ray]")',
    )
    train_parser.add_argument(
        "--ray-address",
        help="the Ray cluster to attach to ('auto': the one `ray start` runs); --collector ray",
    )
    train_parser.add_argument(
        "--num-workers", type=_positive_int, help="Ray workers (with --collector ray)"
    )
    train_parser.add_argument(
        "--envs-per-worker", type=_positive_int, help="envs per Ray worker (with --collector ray)"
    )
    train_parser.set_defaults(handler=train)

    eval_parser = commands.add_parser("eval", help="evaluate a saved model")
    eval_parser.add_argument("--algo", help="the algorithm (default: what the run folder records)")
    eval_parser.add_argument("--env", help="the task (default: what the run folder records)")
    eval_parser.add_argument("--model", required=True, help="a run folder or a model.zip")
    eval_parser.add_argument("--n-episodes", type=_positive_int, default=20)
    eval_parser.add_argument("--seed", type=int, default=0)
    eval_parser.set_defaults(handler=evaluate)

    plot_parser = commands.add_parser("plot", help="plot runs against expert labels")
    plot_parser.add_argument("runs", nargs="+", help="run folders")
    plot_parser.add_argument(
        "--output",
        default=DEFAULT_NAME,
        help=f"the figure (.png, .pdf, .svg, ...), or a folder to write {DEFAULT_NAME} in",
    )
    plot_parser.add_argument("--metric", default="eval/mean_reward", help="a progress.csv column")
    plot_parser.add_argument("--names", help="comma-separated legend names, one per run")
    plot_parser.add_argument(
        "--x",
        help="the x axis: labels (default), interventions (the expert's context switches), "
        "or a progress.csv column",
    )
    plot_parser.add_argument("--title")
    plot_parser.set_defaults(handler=plot)

    play_parser = commands.add_parser(
        "play",
        help='be the expert: label with the keyboard (the [human] extra: pip install "dagger-gym'
        '[human]")',
    )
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
