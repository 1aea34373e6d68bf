"""The kart's action space: continuous steering, or ``K`` evenly spaced steering values.

The reference's kart (Ross, Gordon & Bagnell 2011, §5.1) steers continuously in [-1, 1].
Learners that need a finite set of actions (SEARN's and AggreVaTe's cost-sensitive classifiers,
reference §3.4) get ``discrete_steering=K``: ``Discrete(K)``, action ``k`` steering
``-1 + 2 k / (K - 1)``, and the expert's label the value nearest its continuous command.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

__all__ = ["SteeringActions"]


class SteeringActions:
    """Converts actions to steering commands and the expert's commands to actions.

    Args:
        discrete_steering: None for ``Box(-1, 1, (1,))``, or the number ``K >= 2`` of steering
            values of ``Discrete(K)`` (odd ``K`` includes straight ahead).

    Raises:
        ValueError: For a ``discrete_steering`` that is not None or an integer >= 2.
    """

    def __init__(self, discrete_steering: int | None = None) -> None:
        if discrete_steering is not None and (
            isinstance(discrete_steering, bool)
            or not isinstance(discrete_steering, int | np.integer)
            or discrete_steering < 2
        ):
            raise ValueError(
                "discrete_steering is None (continuous steering) or the number of steering "
                f"values, an integer >= 2 such as 7; got {discrete_steering!r}."
            )
        self.discrete = discrete_steering is not None
        self.levels = np.linspace(-1.0, 1.0, int(discrete_steering or 2))
        """The steering of each discrete action (unused for continuous steering)."""
        self.space: spaces.Space[Any] = (
            spaces.Discrete(int(discrete_steering))
            if self.discrete
            else spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        )

    def steering(self, actions: Any, n: int) -> np.ndarray:
        """The steering commands of ``n`` karts' actions, float64, shape (n,).

        Raises:
            ValueError: For actions of the wrong shape, not finite, or outside ``Discrete(K)``.
        """
        if not self.discrete:
            steering = np.asarray(actions, dtype=np.float64).reshape(-1)
            if steering.shape != (n,) or not np.isfinite(steering).all():
                raise ValueError(
                    f"An action is one finite steering command in [-1, 1] per kart, shape "
                    f"({n}, 1) (or (1,) for one kart); got {actions!r}."
                )
            return steering
        indices = np.asarray(actions).reshape(-1)
        if (
            indices.shape != (n,)
            or not np.issubdtype(indices.dtype, np.integer)
            or not ((indices >= 0) & (indices < self.levels.size)).all()
        ):
            raise ValueError(
                f"With discrete_steering={self.levels.size} an action is an integer in "
                f"0..{self.levels.size - 1} per kart; got {actions!r}."
            )
        return self.levels[indices]

    def actions(self, steering: np.ndarray) -> np.ndarray:
        """The actions nearest the steering commands ``steering`` (shape (n,)): the labels.

        Returns:
            float32 of shape (n, 1) for continuous steering, int64 of shape (n,) for discrete.
        """
        if not self.discrete:
            return steering.astype(np.float32)[:, None]
        step = 2.0 / (self.levels.size - 1)
        return np.rint((steering + 1.0) / step).astype(np.int64)
