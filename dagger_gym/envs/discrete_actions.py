"""One command in [-1, 1] as an action: ``Box(-1, 1, (1,))``, or ``K`` evenly spaced values.

Tasks whose policy sends one continuous command (the kart's steering, the forest drone's
lateral velocity) offer learners that need a finite set of actions (SEARN's and AggreVaTe's
cost-sensitive classifiers, reference §3.4) a ``Discrete(K)`` version: action ``k`` commands
``-1 + 2 k / (K - 1)``, and the expert's label is the value nearest its continuous command.
:class:`CommandActions` is that mapping, written once; each family subclasses it with its own
argument's name and words (:class:`~dagger_gym.envs.kart.steering.SteeringActions`,
:class:`~dagger_gym.envs.quadrotor.actions.LateralActions`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

__all__ = ["CommandActions"]


class CommandActions:
    """Converts actions to commands in [-1, 1], and commands (the expert's) to actions.

    Subclasses set the words of the messages: :attr:`argument` (the env's argument giving
    ``K``), :attr:`continuous_name` (what ``None`` means), :attr:`values_name` (what the ``K``
    values are), and may override :meth:`_continuous_error` and :attr:`per_item`.

    Args:
        n_values: None for ``Box(-1, 1, (1,), float32)``, or the number ``K >= 2`` of
            values of ``Discrete(K)`` (odd ``K`` includes 0).

    Raises:
        ValueError: For an ``n_values`` that is not None or an integer >= 2.
    """

    argument = "n_values"
    """The env's argument that sets ``K``, as the messages name it."""
    continuous_name = "a continuous command"
    """What ``None`` gives, as the messages name it."""
    values_name = "command values"
    """What the ``K`` values are, as the messages name it."""
    per_item = ""
    """Appended to "an integer in 0..K-1" in messages about batched actions (" per kart")."""

    def __init__(self, n_values: int | None = None) -> None:
        if n_values is not None and (
            isinstance(n_values, bool) or not isinstance(n_values, int | np.integer) or n_values < 2
        ):
            raise ValueError(
                f"{self.argument} is None ({self.continuous_name}) or the number of "
                f"{self.values_name}, an integer >= 2 such as 7; got {n_values!r}."
            )
        self.discrete = n_values is not None
        self.levels = np.linspace(-1.0, 1.0, int(n_values or 2))
        """The command of each discrete action (unused for continuous commands)."""
        self.space: spaces.Space[Any] = (
            spaces.Discrete(int(n_values))
            if n_values is not None
            else spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        )

    def _continuous_error(self, actions: Any, n: int) -> str:
        """The message for continuous actions of the wrong shape or not finite."""
        numbers = "1 finite number" if n == 1 else f"{n} finite numbers"
        return f"The action must be {numbers} (the action space is {self.space}), got {actions!r}."

    def commands(self, actions: Any, n: int) -> np.ndarray:
        """The commands of ``n`` actions, float64, shape (n,); continuous ones are not clipped.

        Raises:
            ValueError: For actions of the wrong shape, not finite, or outside ``Discrete(K)``.
        """
        if not self.discrete:
            commands = np.asarray(actions, dtype=np.float64).reshape(-1)
            if commands.shape != (n,) or not np.isfinite(commands).all():
                raise ValueError(self._continuous_error(actions, n))
            return commands
        indices = np.asarray(actions).reshape(-1)
        if (
            indices.shape != (n,)
            or not np.issubdtype(indices.dtype, np.integer)
            or not ((indices >= 0) & (indices < self.levels.size)).all()
        ):
            raise ValueError(
                f"With {self.argument}={self.levels.size} an action is an integer in "
                f"0..{self.levels.size - 1}{self.per_item}; got {actions!r}."
            )
        return self.levels[indices]

    def labels(self, commands: np.ndarray) -> np.ndarray:
        """The actions nearest the commands ``commands`` (shape (n,)): the expert's labels.

        Returns:
            float32 of shape (n, 1) for a continuous command, int64 of shape (n,) for
            discrete ones (the nearest value; commands outside [-1, 1] count as the bound).
        """
        if not self.discrete:
            return np.asarray(commands).astype(np.float32)[:, None]
        step = 2.0 / (self.levels.size - 1)
        return np.rint((np.clip(commands, -1.0, 1.0) + 1.0) / step).astype(np.int64)
