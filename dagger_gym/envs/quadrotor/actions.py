"""The forest's action space: a continuous lateral velocity, or ``K`` evenly spaced ones.

The reference's drone (Ross et al., ICRA 2013; reference §5.5.1) steers with a continuous
lateral velocity. Learners that need a finite set of actions (SEARN's and AggreVaTe's
cost-sensitive classifiers, reference §3.4) get ``discrete_lateral=K``: ``Discrete(K)``,
action ``k`` commanding ``-1 + 2 k / (K - 1)`` of the maximum lateral speed, and the expert's
label the value nearest its continuous command. The mapping is
:class:`~dagger_gym.envs.discrete_actions.CommandActions`, shared with the kart's
``discrete_steering``; this module names it for the drone, one action at a time.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.envs.discrete_actions import CommandActions

__all__ = ["LateralActions"]


class LateralActions(CommandActions):
    """Converts actions to lateral velocity commands and the expert's commands to actions.

    Args:
        discrete_lateral: None for ``Box(-1, 1, (1,))``, or the number ``K >= 2`` of lateral
            velocity values of ``Discrete(K)`` (odd ``K`` includes straight ahead).

    Raises:
        ValueError: For a ``discrete_lateral`` that is not None or an integer >= 2.
    """

    argument = "discrete_lateral"
    continuous_name = "a continuous lateral velocity"
    values_name = "lateral velocity values"

    def __init__(self, discrete_lateral: int | None = None) -> None:
        super().__init__(discrete_lateral)

    def command(self, action: Any) -> float:
        """The lateral velocity command of ``action``, in [-1, 1] (continuous ones clipped).

        Raises:
            ValueError: For an action of the wrong shape, not finite, or outside ``Discrete(K)``.
        """
        return float(np.clip(self.commands(action, 1)[0], -1.0, 1.0))

    def label(self, command: float) -> Any:
        """The action nearest the command ``command`` (in [-1, 1]): the expert's label.

        Returns:
            float32 of shape (1,) for a continuous lateral velocity, an int64 scalar for
            discrete ones.
        """
        return self.labels(np.array([command]))[0]
