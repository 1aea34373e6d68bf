"""The zoo: hyperparameters of each algorithm keyed by env id (``zoo/<algo>.yml``).

Each file maps env ids, and the fallback key ``default``, to the trainer's constructor keyword
arguments plus a few run settings (``policy``, ``n_timesteps``, ``env_kwargs``), as in
rl-baselines3-zoo. Several settings of one algorithm on one task are variants, keyed
``ENV_ID@VARIANT`` (``DaggerGym/Handwriting-v0@mlp``) and chosen with ``--variant``. Files
are read with ``yaml.safe_load``; nothing in them is executed.
"""

from __future__ import annotations

import inspect
import warnings
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from dagger_gym.naming import did_you_mean

__all__ = [
    "RUN_KEYS",
    "ZooError",
    "available_algos",
    "check_keys",
    "check_types",
    "load_hyperparams",
    "parse_overrides",
    "read_zoo",
    "yaml_problem",
]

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
        hint = did_you_mean(algo, available_algos())
        raise ZooError(f"No zoo file for the algorithm {algo!r}.{hint} Known: {available_algos()}.")
    try:
        with open(path, encoding="utf-8") as handle:
            content = yaml.safe_load(handle) or {}
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as error:
        raise ZooError(f"cannot read the zoo file {path}: {yaml_problem(error)}") from None
    if not isinstance(content, dict):
        raise ZooError(f"{path} must map env ids (and 'default') to hyperparameters.")
    return content


def yaml_problem(error: Exception) -> str:
    r"""One line saying where and why a YAML file (or value) could not be read.

    Args:
        error: What reading raised: a ``yaml.YAMLError`` (with the line and column where
            PyYAML has them), a ``UnicodeDecodeError`` or an ``OSError``.

    Returns:
        ``"line 3, column 5: found character '\t' that cannot start any token"``, and for a
        tag that ``yaml.safe_load`` refuses to construct (``!!python/object``), that it runs no
        code.
    """
    if isinstance(error, yaml.MarkedYAMLError):
        mark = error.problem_mark or error.context_mark
        problem = str(error.problem or error.context or "not valid YAML")
        if error.context and error.problem:
            start = error.context_mark
            at = f" that starts at line {start.line + 1}" if start is not None else ""
            problem += f" ({error.context}{at})"
        if "constructor for the tag" in problem:
            problem += " (dagger-gym reads YAML with yaml.safe_load, which builds no objects)"
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        return " ".join(f"{where}{problem}".split())
    if isinstance(error, UnicodeDecodeError):
        return f"it is not UTF-8 text ({error.reason} at byte {error.start})"
    if isinstance(error, OSError):
        return error.strerror or str(error)
    return " ".join(str(error).split())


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
        ZooError: For a missing file, an entry that is not a mapping, unknown keys, or values
            of a type the constructor's annotation excludes.
    """
    zoo = read_zoo(algo, conf_file)
    if variant is not None:
        key = f"{env_id}@{variant}"
        if key not in zoo:
            known = sorted(k.split("@", 1)[1] for k in zoo if k.startswith(f"{env_id}@"))
            hint = did_you_mean(variant, known)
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
    where = f"{algo} on {env_id}"
    params = {**_renamed_keys(entry, where), **_renamed_keys(overrides or {}, where)}
    if trainer is not None:
        check_keys(params, trainer, where)
        params = check_types(params, trainer, where)
    return params


def _renamed_keys(params: dict[str, Any], where: str) -> dict[str, Any]:
    """Old argument names (``rollout_steps``) under their new ones, as the trainers accept them."""
    from dagger_gym.trainers.imitation.arguments import RENAMED

    renamed: dict[str, Any] = {}
    for key, value in params.items():
        new = RENAMED.get(key)
        if new is None:
            renamed[key] = value
            continue
        if new in params:
            raise ZooError(f"{where} sets both {key!r} and its new name {new!r}; keep {new!r}.")
        warnings.warn(f"{key!r} ({where}) is now called {new!r}.", DeprecationWarning, stacklevel=3)
        renamed[new] = value
    return renamed


def check_keys(params: dict[str, Any], trainer: type, where: str) -> None:
    """Raise :class:`ZooError` for a key that is neither a run key nor a constructor argument."""
    from dagger_gym.trainers.imitation.arguments import RENAMED

    valid = set(RUN_KEYS) | _constructor_arguments(trainer)
    for key in params:
        if key not in valid:
            hint = did_you_mean(key, sorted(valid))
            formers = [name for name in sorted(RENAMED) if did_you_mean(key, [name])]
            if not hint and formers:  # a misspelt old name: point at its new one
                hint = f" Did you mean {RENAMED[formers[0]]!r} (formerly {formers[0]!r})?"
            raise ZooError(
                f"Unknown hyperparameter {key!r} for {where}.{hint} Valid keys: {sorted(valid)}."
            )


# The annotation words a YAML scalar can satisfy; any other word (a class, ``Any``) disables the
# check for that argument, since the constructor then knows better what it accepts.
_SCALAR_TYPES: dict[str, tuple[type, ...]] = {
    "int": (int,),
    "float": (int, float),
    "bool": (bool,),
    "str": (str,),
    "None": (type(None),),
    "Callable": (),
}


def check_types(params: dict[str, Any], trainer: type, where: str) -> dict[str, Any]:
    """Check values against the constructor's scalar annotations (``int``, ``float | None``, ...).

    YAML 1.1 reads ``1e-3`` as a string and ``!!float 1e4`` as a float: a string that is a number
    where a float is expected, and a whole float where an int is expected, are converted.

    Args:
        params: The hyperparameters.
        trainer: The trainer class whose ``__init__`` annotations are read.
        where: What to name in messages (``"dagger on CartPole-v1"``).

    Returns:
        The hyperparameters, converted where that is safe (a new dict).

    Raises:
        ZooError: For a value of a type the argument does not accept.
    """
    checked = dict(params)
    annotations = _constructor_annotations(trainer)
    for key, value in params.items():
        allowed = _allowed_types(annotations.get(key))
        if allowed is None:
            continue
        converted = _convert(value, allowed)
        if converted is _REFUSED:
            raise ZooError(
                f"The hyperparameter {key}={value!r} of {where} must be of type "
                f"{annotations[key]}, got a {type(value).__name__}."
            )
        checked[key] = converted
    return checked


_REFUSED = object()


def _convert(value: Any, allowed: tuple[type, ...]) -> Any:
    if isinstance(value, bool):  # bool is an int subclass: accept it only where bool is asked
        return value if bool in allowed else _REFUSED
    if isinstance(value, allowed):
        return value
    if float in allowed and isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return _REFUSED
    if int in allowed and isinstance(value, float) and value.is_integer():
        return int(value)
    return _REFUSED


def _allowed_types(annotation: str | None) -> tuple[type, ...] | None:
    if annotation is None:
        return None
    words = [word.strip() for word in annotation.split("|")]
    allowed: tuple[type, ...] = ()
    for word in words:
        base = word.split("[", 1)[0].strip()
        if base not in _SCALAR_TYPES:
            return None
        allowed += _SCALAR_TYPES[base]
    return allowed


def _constructor_annotations(trainer: type) -> dict[str, str]:
    found: dict[str, str] = {}
    for klass in inspect.getmro(trainer):
        if klass.__module__.startswith("stable_baselines3"):
            break
        if "__init__" not in vars(klass):
            continue
        for name, parameter in inspect.signature(vars(klass)["__init__"]).parameters.items():
            if parameter.annotation is not parameter.empty and name not in found:
                annotation = parameter.annotation
                found[name] = annotation if isinstance(annotation, str) else repr(annotation)
    return found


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
        ZooError: For an item without ``=`` or a key, a value that is not valid YAML, or a key
            given twice.
    """
    overrides: dict[str, Any] = {}
    for index, pair in enumerate(pairs):
        key, sep, value = pair.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ZooError(
                f"Hyperparameter overrides are key=value, got {pair!r}: "
                f"{_override_fix(key, value, pairs[index + 1 : index + 2])}."
            )
        if key in overrides:
            raise ZooError(f"The hyperparameter {key!r} is given twice ({pair!r}); give it once.")
        try:
            overrides[key] = yaml.safe_load(value)
        except yaml.YAMLError as error:
            reason = str(error).splitlines()[0]
            raise ZooError(
                f"The value of {pair!r} is not valid YAML ({reason}); write e.g. "
                "learner_kwargs={gradient_steps: 20} or net_arch=[64, 64]."
            ) from None
    return overrides


def _override_fix(key: str, value: str, following: list[str]) -> str:
    """How to write an override that lacks its ``=`` or its key."""
    if not key:
        return f"name the key, e.g. steps_per_round={value.strip() or 500}"
    if following and "=" not in following[0]:  # ``steps_per_round 500``: written with a space
        return f"write {key}={following[0]} (no spaces around =)"
    return f"give {key} a value, e.g. {key}=VALUE"
