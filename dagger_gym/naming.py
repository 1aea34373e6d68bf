"""The one "did you mean" helper every error message about a mistyped name uses."""

from __future__ import annotations

import difflib
import inspect
from collections.abc import Callable, Iterable, Mapping
from typing import Any

__all__ = ["check_keywords", "did_you_mean"]


def did_you_mean(name: object, choices: Iterable[str], n: int = 1, cutoff: float = 0.6) -> str:
    """A sentence naming the choices closest to ``name``, or ``""`` if none is close.

    Args:
        name: What the user wrote.
        choices: The valid names.
        n: How many close names to offer at most.
        cutoff: ``difflib``'s similarity threshold in [0, 1].

    Returns:
        ``" Did you mean 'x'?"`` (with a leading space, to append to a message), or ``""``.

    Example:
        >>> did_you_mean("dager", ["dagger", "bc"])
        " Did you mean 'dagger'?"
    """
    close = difflib.get_close_matches(str(name), list(choices), n=n, cutoff=cutoff)
    if not close:
        return ""
    return f" Did you mean {' or '.join(repr(c) for c in close)}?"


def check_keywords(target: Callable[..., Any], kwargs: Mapping[str, Any], argument: str) -> None:
    """Refuse keywords ``target`` does not take, before it is called, naming the close ones.

    What an SB3 user expects of ``policy_kwargs``-like dictionaries (``learner_kwargs``,
    ``model_kwargs``, ``collector_kwargs``): a typo is named at construction, with the
    keywords that exist, not a ``TypeError`` from deep inside a later call.

    Args:
        target: The class or function the keywords go to.
        kwargs: The user's keywords.
        argument: The user's argument that held them (e.g. ``"learner_kwargs"``).

    Raises:
        TypeError: For a keyword ``target`` does not take.
    """
    try:
        parameters = inspect.signature(target).parameters
    except (TypeError, ValueError):  # a builtin without a signature: let the call decide
        return
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
        return
    names = [
        name
        for name, p in parameters.items()
        if name != "self"
        and p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    ]
    for key in kwargs:
        if key not in names:
            owner = getattr(target, "__name__", repr(target))
            raise TypeError(
                f"{argument}: {owner} takes no argument {key!r}.{did_you_mean(key, names)} "
                f"It takes: {', '.join(names) or 'none'}."
            )
