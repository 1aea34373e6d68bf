"""The probabilistic classifiers an inference machine can hold: logistic linear, or an MLP.

The reference's inference machines use a logistic regression (§4.2: "for strongly convex
prediction loss, such as regularized logistic loss"), which is the project's
:class:`~dagger_gym.policies.LinearPolicy` with ``loss="logistic"``; its learner is exact
Follow-the-Leader (:class:`~dagger_gym.learners.ConvexFTL`), the setting of Theorem 4.3. The MLP
is a small tanh network trained by minibatch steps (:class:`~dagger_gym.learners.WarmStartFTL`).
Both expose ``action_scores`` (the class scores, whose softmax is the message) and
``imitation_loss`` (the per-sample cross-entropy the learners minimise).
"""

from __future__ import annotations

from typing import Literal

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from dagger_gym.learners import ConvexFTL, OnlineLearner, WarmStartFTL
from dagger_gym.policies import LinearPolicy
from dagger_gym.policies.networks import tanh_mlp

__all__ = ["CLASSIFIERS", "MLPClassifier", "default_learner", "make_classifier"]

CLASSIFIERS = ("linear", "mlp")
"""The classifier kinds of :func:`make_classifier`."""
ClassifierKind = Literal["linear", "mlp"]


class MLPClassifier(nn.Module):
    """A tanh MLP from the machine's inputs to class scores, with its own Adam optimizer.

    Args:
        n_inputs: Input width.
        n_classes: Classes.
        hidden: Hidden layer sizes.
        learning_rate: Adam's step size.
        l2: Weight decay of the loss (``l2/2 ||W||^2`` over the weight matrices).
    """

    def __init__(
        self,
        n_inputs: int,
        n_classes: int,
        hidden: tuple[int, ...] = (64, 64),
        learning_rate: float = 1e-3,
        l2: float = 1e-5,
    ) -> None:
        super().__init__()
        self.net = tanh_mlp(n_inputs, n_classes, hidden)
        self.l2 = float(l2)
        self.optimizer = torch.optim.Adam(self.parameters(), lr=learning_rate)

    def action_scores(self, obs: torch.Tensor) -> torch.Tensor:
        """Class scores (logits), ``(batch, n_classes)``."""
        return self.net(obs.to(torch.float32))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """The class scores."""
        return self.action_scores(obs)

    def imitation_loss(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Per-sample cross-entropy toward ``actions`` plus the weight penalty."""
        data = nn.functional.cross_entropy(
            self.action_scores(obs), actions.long().reshape(-1), reduction="none"
        )
        penalty = sum(
            (m.weight.pow(2).sum() for m in self.net if isinstance(m, nn.Linear)),
            torch.zeros(()),
        )
        return data + 0.5 * self.l2 * penalty


def make_classifier(
    kind: ClassifierKind, n_inputs: int, n_classes: int, seed: int = 0, l2: float = 1e-4
) -> nn.Module:
    """A fresh classifier of ``kind`` (``"linear"``: logistic LinearPolicy; ``"mlp"``).

    Args:
        kind: ``"linear"`` or ``"mlp"``.
        n_inputs: Input width (:func:`~dagger_gym.structured.inference.input_size`).
        n_classes: Classes.
        seed: Seed of the initial weights.
        l2: The regulariser's strength (what makes the logistic loss strongly convex).
    """
    if kind not in CLASSIFIERS:
        raise ValueError(f"classifier must be one of {CLASSIFIERS}, got {kind!r}.")
    torch.manual_seed(seed)
    if kind == "mlp":
        return MLPClassifier(n_inputs, n_classes, l2=l2 * 0.1)
    space = gym.spaces.Box(-np.inf, np.inf, (n_inputs,), np.float32)
    return LinearPolicy(
        space, gym.spaces.Discrete(n_classes), lambda _: 1e-2, loss="logistic", l2=l2
    )


def default_learner(classifier: nn.Module) -> OnlineLearner:
    """Exact Follow-the-Leader for a linear classifier, warm-started minibatch FTL otherwise."""
    if isinstance(classifier, LinearPolicy):
        return ConvexFTL(max_iter=60)
    return WarmStartFTL(batch_size=256)
