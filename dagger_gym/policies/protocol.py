"""What a learner may call on a policy, and which policies are composites.

An online learner (:mod:`dagger_gym.learners`) trains one module at a time through
:class:`TrainablePolicy`: its parameters, train/eval mode, and the per-sample loss, which is
either the module's own ``imitation_loss`` (the linear policies' hinge, logistic and ridge
losses) or the negative log-likelihood under ``get_distribution`` (SB3 policies). A type
checker holds the learners to this protocol.

A *composite* policy (a mixture of policies, one policy per time step) is not trained as a
whole: it declares ``composite = True``, and its trainer says each round which component the
learner trains (``ImitationAlgorithm._trained_module``). Hedge is the exception that proves the
rule: it trains only a mixture's weights (``set_weights``), never its components.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, Protocol, runtime_checkable

from torch import nn

__all__ = ["TrainablePolicy", "WeightedMixture", "is_composite"]


@runtime_checkable
class TrainablePolicy(Protocol):
    """The calls a learner makes on the module it trains (an SB3 policy satisfies it)."""

    def parameters(self, recurse: bool = True) -> Iterator[nn.Parameter]:
        """The trainable parameters (given to the optimizer, clipped by gradient norm)."""
        ...

    def train(self, mode: bool = True) -> Any:
        """Training mode while fitting, evaluation mode while scoring."""
        ...

    def get_distribution(self, obs: Any) -> Any:
        """The action distribution (SB3); the default loss is its negative log-likelihood."""
        ...


@runtime_checkable
class WeightedMixture(Protocol):
    """A mixture whose weights a learner may set (Hedge, reference §3.1)."""

    components: list[nn.Module]

    def set_weights(self, weights: Any) -> None:
        """Replace the mixing weights of the learned components."""
        ...


def is_composite(policy: object) -> bool:
    """Whether ``policy`` is made of components trained one at a time (no joint optimizer)."""
    return bool(getattr(type(policy), "composite", False))


def has_own_loss(policy: object) -> bool:
    """Whether the module defines its own per-sample ``imitation_loss(obs, actions)``."""
    return callable(getattr(policy, "imitation_loss", None)) and not is_composite(policy)
