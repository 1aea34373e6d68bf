"""The kart's action space: continuous steering, or ``K`` evenly spaced steering values.

The reference's kart (Ross, Gordon & Bagnell 2011, §5.1) steers continuously in [-1, 1].
Learners that need a finite set of actions (SEARN's and AggreVaTe's cost-sensitive classifiers,
reference §3.4) get ``discrete_steering=K``: ``Discrete(K)``, action ``k`` steering
``-1 + 2 k / (K - 1)``, and the expert's label the value nearest its continuous command. The
mapping is :class:`~dagger_gym.envs.discrete_actions.CommandActions`, shared with the forest
drone's lateral velocity; this module names it for the kart, batched over karts.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.envs.discrete_actions import CommandActions

__all__ = ["SteeringActions"]


class SteeringActions(CommandActions):
    """Converts actions to steering commands and the expert's commands to actions.

    Args:
        discrete_steering: None for ``Box(-1, 1, (1,))``, or the number ``K >= 2`` of steering
            values of ``Discrete(K)`` (odd ``K`` includes straight ahead).

    Raises:
        ValueError: For a ``discrete_steering`` that is not None or an integer >= 2.
    """

    argument = "discrete_steering"
    continuous_name = "continuous steering"
    values_name = "steering values"
    per_item = " per kart"

    def __init__(self, discrete_steering: int | None = None) -> None:
        super().__init__(discrete_steering)

    def _continuous_error(self, actions: Any, n: int) -> str:
        return (
            f"An action is one finite steering command in [-1, 1] per kart, shape "
            f"({n}, 1) (or (1,) for one kart); got {actions!r}."
        )

    def steering(self, actions: Any, n: int) -> np.ndarray:
        """The steering commands of ``n`` karts' actions, float64, shape (n,).

        Raises:
            ValueError: For actions of the wrong shape, not finite, or outside ``Discrete(K)``.
        """
        return self.commands(actions, n)

    def actions(self, steering: np.ndarray) -> np.ndarray:
        """The actions nearest the steering commands ``steering`` (shape (n,)): the labels.

        Returns:
            float32 of shape (n, 1) for continuous steering, int64 of shape (n,) for discrete.
        """
        return self.labels(steering)
