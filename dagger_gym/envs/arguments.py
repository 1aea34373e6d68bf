"""Checks of the envs' number arguments: a ``ValueError`` naming the argument and what it takes.

``gymnasium.make("DaggerGym/Kart-v0", track_seed="a")`` must say ``track_seed must be an
integer >= 0, got 'a'``, not ``invalid literal for int()``: an argument is checked before
anything converts it (``docs/adding-a-task.md``, "Checked arguments"). Booleans are refused
where a number is meant (``True`` is an ``int`` to Python, rarely what a caller meant).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["check_flag", "check_integer", "check_number", "check_size"]


def check_integer(name: str, value: object, minimum: int | None = None) -> int:
    """``value`` as an int, or a ValueError naming ``name`` (and ``minimum``, if any).

    Args:
        name: The argument's name, as the caller spelled it.
        value: What was passed.
        minimum: The smallest allowed value, if any.
    """
    bound = "" if minimum is None else f" >= {minimum}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer{bound}, got {value!r}.")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be an integer{bound}, got {value!r}.")
    return int(value)


def check_number(
    name: str, value: object, *, minimum: float | None = None, positive: bool = False
) -> float:
    """``value`` as a finite float, or a ValueError naming ``name`` and the allowed range.

    Args:
        name: The argument's name.
        value: What was passed (an int or a float; not a bool or a string).
        minimum: The smallest allowed value, if any.
        positive: Require ``value > 0``.
    """
    bound = " > 0" if positive else "" if minimum is None else f" >= {minimum:g}"
    message = f"{name} must be a finite number{bound}, got {value!r}."
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(message)
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(message)
    if (positive and number <= 0) or (minimum is not None and number < minimum):
        raise ValueError(message)
    return number


def check_flag(name: str, value: object) -> bool:
    """``value`` as a bool (``True``/``False``, or numpy's), or a ValueError naming ``name``."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}.")
    return bool(value)


def check_size(name: str, value: object, minimum: int, example: str) -> tuple[int, int]:
    """``value`` as a pair of integers >= ``minimum``, or a ValueError naming ``name``.

    Args:
        name: The argument's name.
        value: What was passed (a tuple or list of two integers).
        minimum: The smallest allowed entry.
        example: What the pair means and a valid value, for the message
            (``"(width, height), e.g. (25, 19)"``).
    """
    message = f"{name} is {example}, both integers >= {minimum}; got {value!r}."
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ValueError(message)
    if len(value) != 2:
        raise ValueError(message)
    entries = []
    for entry in value:
        if isinstance(entry, (bool, np.bool_)) or not isinstance(entry, (int, np.integer)):
            raise ValueError(message)
        if entry < minimum:
            raise ValueError(message)
        entries.append(int(entry))
    return entries[0], entries[1]
