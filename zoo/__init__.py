"""The zoo: hyperparameters of each algorithm keyed by env id (``zoo/<algo>.yml``).

Each file maps env ids, and the fallback key ``default``, to the trainer's constructor keyword
arguments plus a few run settings (``policy``, ``n_timesteps``, ``env_kwargs``), as in
rl-baselines3-zoo. Several settings of one algorithm on one task are variants, keyed
``ENV_ID@VARIANT`` (``DaggerGym/Handwriting-v0@mlp``) and chosen with ``--variant``. Files
are read with ``yaml.safe_load``; nothing in them is executed.
"""

from __future__ import annotations

import difflib
import inspect
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

__all__ = ["RUN_KEYS", "ZooError", "available_algos", "load_hyperparams", "parse_overrides"]

RUN_KEYS = ("policy", "n_timesteps", "env_kwargs")
"""Keys of a zoo entry that configure the run rather than the trainer's constructor."""


class ZooError(ValueError):
    """A zoo file, key or override that does not fit."""


def _zoo_file(algo: str) -> Path:
    return Path(str(resources.files(__name__).joinpath(f"{algo}.yml")))


def available_algos() -> list[str]:
    """The algorithms that have a zoo file."""
    folder = Path(str(resources.files(__name__)))
    return sorted(p.stem for p in folder.glob("*.yml"))


def read_zoo(algo: str, conf_file: str | Path | None = None) -> dict[str, Any]:
    """The whole zoo mapping of ``algo`` (or of ``conf_file``)."""
    path = Path(conf_file) if conf_file is not None else _zoo_file(algo)
    if not path.exists():
        if conf_file is not None:
            raise ZooError(f"The config file {path} does not exist.")
        close = difflib.get_close_matches(algo, available_algos(), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ZooError(f"No zoo file for the algorithm {algo!r}.{hint} Known: {available_algos()}.")
    with open(path, encoding="utf-8") as handle:
        content = yaml.safe_load(handle) or {}
    if not isinstance(content, dict):
        raise ZooError(f"{path} must map env ids (and 'default') to hyperparameters.")
    return content


def load_hyperparams(
    algo: str,
    env_id: str,
    trainer: type | None = None,
    conf_file: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    variant: str | None = None,
) -> dict[str, Any]:
    """The resolved hyperparameters of ``algo`` on ``env_id``.

    The entry for ``env_id`` (else ``default``) is taken from the algorithm's zoo file (or
    ``conf_file``), then ``overrides`` are applied. Every key must be a constructor argument
    of ``trainer`` or one of :data:`RUN_KEYS`; an unknown key names the closest valid one.

    Args:
        algo: Algorithm name (``dagger``, ``bc``, ...).
        env_id: The task.
        trainer: The trainer class whose constructor the keys are checked against.
        conf_file: A YAML file to use instead of the shipped one.
        overrides: Key/value pairs that win over the file.
        variant: A named variant: the entry ``ENV_ID@VARIANT``.

    Returns:
        The hyperparameters (a new dict).

    Raises:
        ZooError: For a missing file, an entry that is not a mapping, or unknown keys.
    """
    zoo = read_zoo(algo, conf_file)
    if variant is not None:
        key = f"{env_id}@{variant}"
        if key not in zoo:
            known = sorted(k.split("@", 1)[1] for k in zoo if k.startswith(f"{env_id}@"))
            close = difflib.get_close_matches(variant, known, n=1)
            hint = f" Did you mean {close[0]!r}?" if close else ""
            raise ZooError(
                f"The zoo for {algo!r} has no variant {variant!r} of {env_id!r}.{hint} "
                f"Variants: {known or 'none'}."
            )
        entry = zoo[key]
    else:
        entry = zoo.get(env_id, zoo.get("default"))
    if entry is None:
        raise ZooError(
            f"The zoo for {algo!r} has no entry for {env_id!r} and no 'default' entry; add one."
        )
    if not isinstance(entry, dict):
        raise ZooError(
            f"The zoo entry {env_id!r} of {algo!r} must be a mapping of hyperparameters."
        )
    params = {**entry, **(overrides or {})}
    if trainer is not None:
        check_keys(params, trainer, f"{algo} on {env_id}")
    return params


def check_keys(params: dict[str, Any], trainer: type, where: str) -> None:
    """Raise :class:`ZooError` for a key that is neither a run key nor a constructor argument."""
    valid = set(RUN_KEYS) | _constructor_arguments(trainer)
    for key in params:
        if key not in valid:
            close = difflib.get_close_matches(key, sorted(valid), n=1)
            hint = f" Did you mean {close[0]!r}?" if close else ""
            raise ZooError(
                f"Unknown hyperparameter {key!r} for {where}.{hint} Valid keys: {sorted(valid)}."
            )


def _constructor_arguments(trainer: type) -> set[str]:
    names: set[str] = set()
    for klass in inspect.getmro(trainer):
        if klass.__module__.startswith("stable_baselines3"):
            break
        if "__init__" not in vars(klass):
            continue
        signature = inspect.signature(vars(klass)["__init__"])
        names |= {
            name
            for name, parameter in signature.parameters.items()
            if parameter.kind not in (parameter.VAR_KEYWORD, parameter.VAR_POSITIONAL)
        }
    return names - {"self", "env", "expert", "_init_setup_model"}


def parse_overrides(pairs: list[str]) -> dict[str, Any]:
    """Parse ``key=value`` strings (values read as YAML: numbers, lists, dicts, booleans).

    Raises:
        ZooError: For an item without ``=``.
    """
    overrides: dict[str, Any] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ZooError(f"Hyperparameter overrides are key=value, got {pair!r}.")
        overrides[key.strip()] = yaml.safe_load(value)
    return overrides
