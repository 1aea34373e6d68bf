"""What a learner may call on a policy, and which policies are composites.

An online learner (:mod:`dagger_gym.learners`) trains one ``nn.Module`` at a time: its
parameters, train/eval mode, and the per-sample loss, which is either the module's own
(:class:`SupportsImitationLoss`, :class:`SupportsCostSensitiveLoss`: the linear policies' hinge,
logistic and ridge losses) or the negative log-likelihood under the action distribution of a
:class:`TrainablePolicy` (SB3 policies). The loss functions of :mod:`dagger_gym.learners.losses`
narrow the module to these protocols with the guards below, so that a type checker holds each
call to the protocol that declares it.

A *composite* policy (a mixture of policies, one policy per time step) is not trained as a
whole: it declares ``composite = True``, and its trainer says each round which component the
learner trains (``ImitationAlgorithm._trained_module``). Hedge is the exception that proves the
rule: it trains only a mixture's weights (:class:`WeightedMixture`), never its components.

The guards test the attribute on the instance, as ``isinstance`` on a runtime-checkable
protocol would, but with one ``getattr``: they run at every gradient step, where a protocol
``isinstance`` (which walks the protocol's members each call) costs several times as much.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import Any, Protocol, TypeGuard, runtime_checkable

import torch
from torch import nn

__all__ = [
    "SupportsActionScores",
    "SupportsCostSensitiveLoss",
    "SupportsImitationLoss",
    "TrainablePolicy",
    "WeightedMixture",
    "has_action_scores",
    "has_distribution",
    "has_own_cost_sensitive_loss",
    "has_own_loss",
    "is_composite",
]


@runtime_checkable
class TrainablePolicy(Protocol):
    """A module trained by the default loss, the NLL of its action distribution (SB3 policies)."""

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
class SupportsImitationLoss(Protocol):
    """A module with its own per-sample imitation loss (the linear policies)."""

    def imitation_loss(self, obs: Any, actions: torch.Tensor) -> torch.Tensor:
        """One loss per sample toward the expert's ``actions``."""
        ...


@runtime_checkable
class SupportsCostSensitiveLoss(Protocol):
    """A module with its own per-sample cost-sensitive loss (the linear policies)."""

    def cost_sensitive_loss(self, obs: Any, costs: torch.Tensor) -> torch.Tensor:
        """One loss per sample, given a cost per action (``costs``: (batch, n_actions))."""
        ...


@runtime_checkable
class SupportsActionScores(Protocol):
    """A module whose greedy action is the argmax of per-action scores it computes itself."""

    def action_scores(self, obs: Any) -> torch.Tensor:
        """The raw per-action scores, shape (batch, n_actions)."""
        ...


@runtime_checkable
class WeightedMixture(Protocol):
    """A mixture whose weights a learner may set (Hedge, reference §3.1)."""

    @property
    def components(self) -> Iterable[nn.Module]:
        """The mixed policies (Hedge's default candidates)."""
        ...

    def set_weights(self, weights: Sequence[float]) -> None:
        """Replace the mixing weights of the learned components."""
        ...


def is_composite(policy: object) -> bool:
    """Whether ``policy`` is made of components trained one at a time (no joint optimizer)."""
    return bool(getattr(type(policy), "composite", False))


def has_own_loss(policy: object) -> TypeGuard[SupportsImitationLoss]:
    """Whether the module defines its own per-sample ``imitation_loss(obs, actions)``.

    A composite's ``imitation_loss`` is not its own: it raises, saying which component to train.
    """
    return callable(getattr(policy, "imitation_loss", None)) and not is_composite(policy)


def has_own_cost_sensitive_loss(policy: object) -> TypeGuard[SupportsCostSensitiveLoss]:
    """Whether the module defines its own per-sample ``cost_sensitive_loss(obs, costs)``."""
    return callable(getattr(policy, "cost_sensitive_loss", None)) and not is_composite(policy)


def has_distribution(policy: nn.Module) -> TypeGuard[TrainablePolicy]:
    """Whether the module has an SB3 action distribution, ``get_distribution(obs)``.

    ``parameters`` and ``train`` come with ``nn.Module``; only the distribution is tested.
    """
    return callable(getattr(policy, "get_distribution", None))


def has_action_scores(policy: object) -> TypeGuard[SupportsActionScores]:
    """Whether the module computes its own per-action scores, ``action_scores(obs)``."""
    return callable(getattr(policy, "action_scores", None))
