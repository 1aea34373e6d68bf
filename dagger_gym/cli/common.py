"""What every ``dagger-gym`` command shares: the one-line error and the argument checks."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

__all__ = ["FLAG_KEYS", "CommandError", "int_at_least", "one_line", "parse_hyperparams"]

FLAG_KEYS = {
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


def one_line(text: object) -> str:
    """``text`` with every run of whitespace (newlines included) made one space."""
    return " ".join(str(text).split())


def int_at_least(minimum: int) -> Callable[[str], int]:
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


def parse_hyperparams(pairs: list[str]) -> dict[str, Any]:
    """The ``--hyperparams KEY=VALUE ...`` overrides, refusing keys that a flag sets.

    Raises:
        CommandError: For a key such as ``seed``, naming its flag.
        dagger_gym.zoo.ZooError: For an item that is not ``key=value`` or a value that is not
            YAML.
    """
    from dagger_gym.zoo import parse_overrides

    overrides = parse_overrides(pairs)
    for key in overrides:
        if key in FLAG_KEYS:
            flag = FLAG_KEYS[key]
            raise CommandError(
                f"--hyperparams cannot set {key!r}: the command line sets it; use {flag} instead."
            )
    return overrides
