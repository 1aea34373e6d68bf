"""The optional extras (``pip install "dagger-gym[human]"``, ...), named before they are needed.

The CLI and the benchmarks call :func:`require_extra` before they import an extra's package, so
that a missing one is a line naming the ``pip install`` to run, not a traceback half-way through
a run (and no run folder is left behind).
"""

from __future__ import annotations

import importlib

from dagger_gym.runs import RunError

__all__ = ["EXTRAS", "MissingExtraError", "require_extra"]

EXTRAS: dict[str, tuple[str, ...]] = {
    "human": ("pygame",),
    "minari": ("minari",),
    "highway": ("highway_env",),
    "mujoco": ("mujoco", "gymnasium_robotics"),
    "ray": ("ray",),
}
"""The optional extras of ``pyproject.toml`` and the modules each one installs."""


class MissingExtraError(RunError, ImportError):
    """An optional extra (``pip install "dagger-gym[NAME]"``) that is not installed."""


def require_extra(extra: str, needed_by: str) -> None:
    """Import the modules of the optional ``extra``, or say in one line how to install it.

    Args:
        extra: A key of :data:`EXTRAS` (``"human"``, ``"ray"``, ...).
        needed_by: What needs it, for the message (``"dagger-gym play"``).

    Raises:
        MissingExtraError: If one of its modules cannot be imported, naming the ``pip install``.
    """
    for module in EXTRAS[extra]:
        try:
            importlib.import_module(module)
        except ImportError as error:
            reason = " ".join(str(error).split()) or f"no module {module!r}"
            install = f'pip install "dagger-gym[{extra}]"'
            raise MissingExtraError(
                f"{needed_by} needs the [{extra}] extra ({reason}): {install}"
            ) from None
