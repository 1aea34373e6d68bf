"""Linear policies with strongly convex losses: the reference's SVMs and ridge regressions.

The guarantees of DAgger with Follow-the-Leader (reference §4.1, Theorems 4.1-4.3) assume a
loss that is strongly convex in the policy's parameters; the reference's experiments meet the
assumption with linear learners, e.g. the multiclass SVMs of the handwriting experiment
(§4.2, Figure 12). :class:`LinearPolicy` is one ``nn.Linear`` on SB3's preprocessed, flattened
observation, trained with a hinge, logistic or squared loss plus ``l2/2 * ||W||^2``, so that
:class:`~dagger_gym.learners.ConvexFTL` can compute the leader exactly.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn
from torch.nn import functional as F

__all__ = ["BOX_LOSSES", "DISCRETE_LOSSES", "MULTI_BINARY_LOSSES", "LinearPolicy"]

DISCRETE_LOSSES = ("hinge", "hinge_pairs", "squared_hinge", "logistic", "ridge")
"""Losses of :class:`LinearPolicy` for ``Discrete`` action spaces."""
BOX_LOSSES = ("ridge",)
"""Losses of :class:`LinearPolicy` for ``Box`` action spaces."""
MULTI_BINARY_LOSSES = ("hinge", "squared_hinge", "logistic")
"""Losses of :class:`LinearPolicy` for ``MultiBinary`` action spaces: one binary classifier per
button (the reference's platformer learner, one linear SVM per button)."""


def _n_outputs(action_space: gym.Space[Any], loss: str) -> int:
    """Number of linear outputs for ``loss`` on ``action_space``; raises for bad combinations."""
    if isinstance(action_space, gym.spaces.Discrete):
        if loss not in DISCRETE_LOSSES:
            raise ValueError(
                f"LinearPolicy has no loss {loss!r} for a Discrete action space; choose one of "
                f"{list(DISCRETE_LOSSES)}."
            )
        if int(action_space.start) != 0:
            raise ValueError(
                f"LinearPolicy needs Discrete actions starting at 0, got start="
                f"{action_space.start}; shift the actions with an ActionWrapper."
            )
        n = int(action_space.n)
        if n < 2:
            raise ValueError(
                f"LinearPolicy needs at least 2 Discrete actions, got {n}: with one action "
                "there is nothing to imitate."
            )
        return n * (n - 1) // 2 if loss == "hinge_pairs" else n
    if isinstance(action_space, gym.spaces.Box):
        if loss not in BOX_LOSSES:
            raise ValueError(
                f"LinearPolicy has no loss {loss!r} for a Box action space; choose one of "
                f"{list(BOX_LOSSES)} (classification losses need Discrete actions)."
            )
        return int(np.prod(action_space.shape))
    if isinstance(action_space, gym.spaces.MultiBinary):
        if loss not in MULTI_BINARY_LOSSES:
            raise ValueError(
                f"LinearPolicy has no loss {loss!r} for a MultiBinary action space; choose one "
                f"of {list(MULTI_BINARY_LOSSES)} (one binary classifier per button)."
            )
        return int(np.prod(action_space.shape))
    raise ValueError(
        f"LinearPolicy does not support {type(action_space).__name__} action spaces (only "
        "Discrete, Box and MultiBinary); use MlpPolicy for them."
    )


class LinearPolicy(BasePolicy):
    """A linear policy ``s = W phi(obs) + b`` with a strongly convex imitation loss.

    ``phi`` is SB3's preprocessing (one-hot for discrete observations, ``/255`` for images)
    followed by the features extractor (by default a flatten). Every per-sample loss includes
    ``l2/2 * ||W||^2`` (the bias is not regularised), so the weighted mean over a batch is the
    regularised objective, strongly convex in ``W`` for ``l2 > 0`` (reference §4.1: the
    condition of Theorems 4.1-4.3). Losses:

    * Discrete actions, scores ``s_k`` per action, label ``y``:

      - ``"hinge"``: the Crammer-Singer multiclass SVM, ``max(0, 1 + max_{k != y} s_k - s_y)``
        (a linear SVM, as in the handwriting experiment, reference §4.2, Figure 12);
      - ``"hinge_pairs"``: the all-pairs reduction (reference §3.2): one binary linear SVM per
        pair of actions ``a < b``, trained on the samples labelled ``a`` or ``b``; the action
        with the most pairwise votes wins (ties go to the larger mean pairwise margin);
      - ``"squared_hinge"``: one-vs-rest L2-loss SVMs, ``sum_k max(0, 1 - y_k s_k)^2`` with
        ``y_k = +1`` for the label and ``-1`` otherwise (liblinear's default linear SVM): smooth,
        so :class:`~dagger_gym.learners.ConvexFTL` solves it exactly;
      - ``"logistic"``: softmax cross-entropy (regularised logistic regression, §4.2);
      - ``"ridge"``: ``1/2 ||s - onehot(y)||^2``, acting by ``argmax_k s_k``.

    * Box actions: ``"ridge"``, ``1/2 ||s - a||^2`` (ridge regression); the action is ``s``,
      clipped to the action bounds by :meth:`predict`.

    * MultiBinary actions (buttons): one binary classifier per button, score ``s_k``, label
      ``y_k`` in {0, 1} read as ``t_k = 2 y_k - 1``; the button is pressed where ``s_k > 0``.
      ``"hinge"``: ``sum_k max(0, 1 - t_k s_k)`` (one linear SVM per button, the reference's
      platformer learner); ``"squared_hinge"``: its square; ``"logistic"``: binary
      cross-entropy per button.

    Args:
        observation_space: The observation space.
        action_space: ``Discrete``, ``Box`` or ``MultiBinary``.
        lr_schedule: Learning-rate schedule of :attr:`optimizer` (used by gradient learners;
            :class:`~dagger_gym.learners.ConvexFTL` ignores it).
        loss: The loss (see above).
        l2: Strength of the L2 regulariser on ``W`` (``>= 0``; ``0`` loses strong convexity).
        bias: Whether the linear map has a bias.
        features_extractor_class: SB3 features extractor (``CombinedExtractor`` for Dict
            observations).
        features_extractor_kwargs: Its keyword arguments.
        normalize_images: Divide image observations by 255.
        optimizer_class: Optimizer of :attr:`optimizer`.
        optimizer_kwargs: Its keyword arguments, excluding the learning rate.

    Raises:
        ValueError: For a loss that does not fit the action space, or an unsupported space.
    """

    _pair_signs: torch.Tensor
    """The sign of each action in each pair (``"hinge_pairs"`` only; a buffer)."""

    def __init__(
        self,
        observation_space: gym.Space[Any],
        action_space: gym.Space[Any],
        lr_schedule: Schedule,
        loss: str = "hinge",
        l2: float = 1e-4,
        bias: bool = True,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[torch.optim.Optimizer] = torch.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ) -> None:
        n_outputs = _n_outputs(action_space, loss)
        if not l2 >= 0:
            raise ValueError(f"l2 must be non-negative, got {l2}; use e.g. l2=1e-4.")
        super().__init__(
            observation_space,
            action_space,
            features_extractor_class,
            features_extractor_kwargs,
            normalize_images=normalize_images,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=False,
        )
        self.loss = loss
        self.l2 = float(l2)
        self.bias = bool(bias)
        self.discrete = isinstance(action_space, gym.spaces.Discrete)
        self.buttons = isinstance(action_space, gym.spaces.MultiBinary)
        self.features_extractor = self.make_features_extractor()
        self.features_dim = self.features_extractor.features_dim
        self.linear = nn.Linear(self.features_dim, n_outputs, bias=self.bias)
        if loss == "hinge_pairs" and isinstance(action_space, gym.spaces.Discrete):
            n = int(action_space.n)
            signs = torch.zeros(n, n_outputs)
            for p, (a, b) in enumerate(itertools.combinations(range(n), 2)):
                signs[a, p], signs[b, p] = 1.0, -1.0
            self.register_buffer("_pair_signs", signs, persistent=False)
        # type[Optimizer] promises only the base class's (params, defaults); every optimizer
        # class takes its learning rate as lr, which SB3's own policies pass the same way.
        make_optimizer: Callable[..., torch.optim.Optimizer] = self.optimizer_class
        self.optimizer = make_optimizer(
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    # ------------------------------------------------------------------ SB3 interface
    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            lr_schedule=self._dummy_schedule,
            loss=self.loss,
            l2=self.l2,
            bias=self.bias,
            features_extractor_class=self.features_extractor_class,
            features_extractor_kwargs=self.features_extractor_kwargs,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
        )
        return data

    def outputs(self, obs: PyTorchObs) -> torch.Tensor:
        """The raw linear outputs (pairwise margins for ``"hinge_pairs"``), shape (batch, m)."""
        return self.linear(self.extract_features(obs, self.features_extractor))

    def forward(self, obs: PyTorchObs) -> torch.Tensor:
        """Scores: one per action for Discrete (the action is their argmax), the action for Box.

        For ``"hinge_pairs"`` the score of an action is its number of pairwise wins plus its
        mean pairwise margin squashed into (0, 1), which only breaks ties between vote counts.
        """
        outputs = self.outputs(obs)
        if self.loss != "hinge_pairs":
            return outputs
        margins = outputs[:, None, :] * self._pair_signs  # (batch, n, pairs), 0 off the pair
        involved = self._pair_signs != 0
        wins = ((margins > 0) & involved).sum(dim=2).to(outputs.dtype)
        mean_margin = (torch.sigmoid(margins) * involved).sum(dim=2) / involved.sum(1).clamp(1)
        return wins + mean_margin

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> torch.Tensor:
        """The action: ``argmax`` of the scores for Discrete, the scores for Box."""
        scores = self(observation)
        if self.discrete:
            return scores.argmax(dim=1)
        shape = self.action_space.shape or ()
        if self.buttons:
            return (scores > 0).to(torch.int8).reshape((-1, *shape))
        return scores.reshape((-1, *shape))

    def action_scores(self, obs: PyTorchObs) -> torch.Tensor:
        """The scores of :meth:`forward` (the cost-regression loss trains them, AggreVaTe)."""
        return self(obs)

    # ------------------------------------------------------------------ losses
    def regulariser(self) -> torch.Tensor:
        """``l2/2 * ||W||^2`` (the bias is not regularised)."""
        return 0.5 * self.l2 * self.linear.weight.pow(2).sum()

    def imitation_loss(self, obs: PyTorchObs, actions: torch.Tensor) -> torch.Tensor:
        """Per-sample regularised loss toward the expert's ``actions`` (used by the learners).

        Args:
            obs: A batch of observations (tensors, as from ``batch_to_torch``).
            actions: The expert's actions: indices for Discrete, vectors for Box.

        Returns:
            A 1-D tensor: the data loss of each sample plus ``l2/2 ||W||^2``.
        """
        outputs = self.outputs(obs)
        if self.discrete:
            data = self._classification_loss(outputs, actions.long().reshape(-1))
        elif self.buttons:
            data = self._button_loss(outputs, actions.reshape(outputs.shape).to(outputs.dtype))
        else:
            target = actions.to(outputs.dtype).reshape(outputs.shape)
            data = 0.5 * (outputs - target).pow(2).sum(dim=1)
        return data + self.regulariser()

    def cost_sensitive_loss(self, obs: PyTorchObs, costs: torch.Tensor) -> torch.Tensor:
        """Per-sample cost-sensitive loss: weighted classification toward the cheapest action.

        The reference's "cost-sensitive classifier" (§3.4) by the standard reduction to
        weighted multiclass classification: a sample with cost vector ``c`` contributes
        ``(max(c) - min(c)) * loss(s, argmin(c))`` with this policy's loss, so samples where the
        choice matters more weigh more, and samples where every action costs the same weigh
        nothing. The regulariser is added once per sample, unweighted, so the objective stays
        strongly convex however the costs are spread.

        Args:
            obs: A batch of observations.
            costs: One cost per action for each sample, shape (batch, n_actions).

        Returns:
            A 1-D tensor of per-sample losses.

        Raises:
            ValueError: For Box action spaces (costs need a finite set of actions).
        """
        if not self.discrete:
            raise ValueError(
                "cost_sensitive_loss needs a Discrete action space (one cost per action); "
                "this LinearPolicy has Box actions: use imitation_loss."
            )
        outputs = self.outputs(obs)
        costs = costs.to(outputs.dtype)
        gap = costs.max(dim=1).values - costs.min(dim=1).values
        data = self._classification_loss(outputs, costs.argmin(dim=1))
        return gap * data + self.regulariser()

    def _button_loss(self, outputs: torch.Tensor, pressed: torch.Tensor) -> torch.Tensor:
        """One binary loss per button, summed: ``pressed`` is 0/1, ``outputs`` the scores."""
        if self.loss == "logistic":
            per_button = F.binary_cross_entropy_with_logits(outputs, pressed, reduction="none")
            return per_button.sum(dim=1)
        margins = F.relu(1.0 - (2.0 * pressed - 1.0) * outputs)
        return (margins.pow(2) if self.loss == "squared_hinge" else margins).sum(dim=1)

    def _classification_loss(self, outputs: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        if self.loss == "logistic":
            return F.cross_entropy(outputs, target, reduction="none")
        if self.loss == "ridge":
            one_hot = F.one_hot(target, outputs.shape[1]).to(outputs.dtype)
            return 0.5 * (outputs - one_hot).pow(2).sum(dim=1)
        if self.loss == "squared_hinge":
            # One-vs-rest L2-loss SVMs (liblinear's default): smooth, so L-BFGS converges.
            signs = 2.0 * F.one_hot(target, outputs.shape[1]).to(outputs.dtype) - 1.0
            return F.relu(1.0 - signs * outputs).pow(2).sum(dim=1)
        if self.loss == "hinge_pairs":
            signs = self._pair_signs[target]  # +1 / -1 on the pairs holding the label, else 0
            return (F.relu(1.0 - signs * outputs) * signs.abs()).sum(dim=1)
        true = outputs.gather(1, target[:, None]).squeeze(1)
        others = outputs.scatter(1, target[:, None], float("-inf")).max(dim=1).values
        return F.relu(1.0 + others - true)
