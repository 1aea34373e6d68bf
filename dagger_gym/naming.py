"""The one "did you mean" helper every error message about a mistyped name uses."""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["did_you_mean"]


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
