"""``dagger-gym``: train from the zoo, evaluate, plot, list, export (as rl-baselines3-zoo does).

Examples::

    dagger-gym train --algo dagger --env CartPole-v1
    dagger-gym train --algo bc --env Pendulum-v1 --hyperparams steps_per_round=1000 --seed 3
    dagger-gym eval --model logs/dagger/CartPole-v1_1
    dagger-gym plot logs/dagger/CartPole-v1_1 logs/bc/CartPole-v1_1 --output curves.png
    dagger-gym play --env DaggerGym/Kart-v0 --algo hg-dagger --rounds 5
    dagger-gym list
    dagger-gym export logs/dagger/CartPole-v1_1 --format minari
    dagger-gym data ocr letter.data -o ocr_letters.npz

A mistake in the command (an unknown name, a value or YAML file that does not parse, a run folder
of another algorithm, a missing optional extra, a Ray cluster that does not answer) is reported
on one line, with exit code 2, as argparse reports its own, and leaves no run folder behind.

The package's modules: :mod:`~dagger_gym.cli.parser` (the flags),
:mod:`~dagger_gym.cli.training` (``train``, ``play``: the commands that write a run folder),
:mod:`~dagger_gym.cli.results` (``eval``, ``plot``, ``list``, ``export``, ``data``) and
:mod:`~dagger_gym.cli.common` (the one-line error, ``--hyperparams``).
"""

from __future__ import annotations

import sys

from dagger_gym.cli.common import CommandError, one_line
from dagger_gym.cli.parser import build_parser
from dagger_gym.runs import RunError, make_run
from dagger_gym.zoo import ZooError

# make_run is re-exported for scripts written when it lived here (benchmarks/figure12_*.py).
__all__ = ["CommandError", "build_parser", "main", "make_run"]


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``dagger-gym`` command.

    Args:
        argv: The arguments (default: ``sys.argv[1:]``).

    Returns:
        0 on success, 2 for a mistake in the command (printed on one line to stderr).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    try:
        args.handler(args)
    except (CommandError, RunError, ZooError) as error:
        print(f"dagger-gym {args.command}: error: {one_line(error)}", file=sys.stderr)
        return 2
    return 0
