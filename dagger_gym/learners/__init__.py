"""No-regret online learners: how the next policy is chosen from the aggregated data (§3.1)."""

from __future__ import annotations

from typing import Any

from dagger_gym.learners.base import LossFunction, OnlineLearner
from dagger_gym.learners.convex import ConvexFTL
from dagger_gym.learners.hedge import Hedge
from dagger_gym.learners.losses import (
    action_scores,
    batch_to_torch,
    cost_regression_losses,
    cost_sensitive_losses,
    imitation_losses,
)
from dagger_gym.learners.online import FTRL, FollowTheLeader, OnlineGradientDescent, WarmStartFTL
from dagger_gym.naming import check_keywords, did_you_mean

LEARNERS: dict[str, type[OnlineLearner]] = {
    "warm_ftl": WarmStartFTL,
    "ftl": FollowTheLeader,
    "ftrl": FTRL,
    "ogd": OnlineGradientDescent,
    "convex_ftl": ConvexFTL,
    "hedge": Hedge,
}
"""Learner names usable as ``learner="..."`` in trainers and zoo files."""


def make_learner(learner: OnlineLearner | str | None, **kwargs: Any) -> OnlineLearner:
    """Build a learner from an instance, a name in :data:`LEARNERS`, or ``None`` (the default).

    Args:
        learner: The learner or its name.
        **kwargs: Constructor arguments when a name is given.

    Returns:
        The learner.

    Raises:
        ValueError: For an unknown name, naming the closest one.
    """
    if isinstance(learner, OnlineLearner):
        if kwargs:
            raise ValueError("learner_kwargs apply to a learner given by name, not to an instance.")
        return learner
    name = "warm_ftl" if learner is None else learner
    if name not in LEARNERS:
        hint = did_you_mean(name, LEARNERS)
        raise ValueError(f"Unknown learner {name!r}.{hint} Choose one of {sorted(LEARNERS)}.")
    check_keywords(LEARNERS[name], kwargs, "learner_kwargs")
    return LEARNERS[name](**kwargs)


__all__ = [
    "FTRL",
    "LEARNERS",
    "ConvexFTL",
    "FollowTheLeader",
    "Hedge",
    "LossFunction",
    "OnlineGradientDescent",
    "OnlineLearner",
    "WarmStartFTL",
    "action_scores",
    "batch_to_torch",
    "cost_regression_losses",
    "cost_sensitive_losses",
    "imitation_losses",
    "make_learner",
]
