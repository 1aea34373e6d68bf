"""Hedge: exponential weights over a finite set of fixed policies (reference §3.1).

When the policy class is finite, DAgger's online learner can be a randomised no-regret
algorithm such as Weighted Majority or Hedge [Freund and Schapire, 1997]: each candidate
policy's probability decreases exponentially in its total loss so far, and the policy played
is the resulting mixture (reference §3.1, no-regret at rate ``O(1/sqrt(N))``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from dagger_gym.data import AggregatedDataset
from dagger_gym.learners.base import _SCORING_CHUNK, LossFunction, OnlineLearner
from dagger_gym.policies.protocol import WeightedMixture

__all__ = ["Hedge"]


class Hedge(OnlineLearner):
    """Exponentially weighted mixture of fixed candidate policies (Hedge).

    After round i, every candidate k is scored by its weighted mean loss ``l_{i,k}`` on the new
    round's data D_i (per-sample losses clipped to ``[0, loss_max]``, since Hedge's guarantee
    needs bounded losses), the scores are accumulated into ``L_k = sum_i l_{i,k}``, and the
    mixture's weights become ``w_k ∝ exp(-eta * L_k)`` (computed as ``exp(-eta (L_k - min L))``
    so that no weight underflows to an all-zero vector). The trained policy, a mixture over
    the same candidates (``dagger_gym.policies.MixturePolicy``, a
    :class:`~dagger_gym.policies.WeightedMixture`), receives them through
    ``policy.set_weights(w)``; Hedge never trains the candidates, nor calls anything else on the
    mixture but reading its ``components`` (the default candidates).

    Regret: for losses in ``[0, B]`` (``B = loss_max``) over T rounds and K candidates, the
    mixture's expected loss exceeds the best candidate's by at most
    ``ln(K) / eta + eta T B^2 / 8`` in total; :meth:`tuned_eta` (``eta = sqrt(8 ln K / T) / B``)
    makes this ``B sqrt(T ln(K) / 2) = O(sqrt(T log K))``, i.e. an average regret
    ``O(sqrt(log K / T))`` that vanishes: Hedge is no-regret (reference §3.1).

    Args:
        candidates: The fixed candidate policies, scored with the learner's ``loss_fn``
            (modules the loss understands, e.g. SB3 policies). ``None``: use the
            ``components`` of the mixture given to :meth:`setup`.
        eta: Learning rate (``>= 0``; 0 keeps the weights uniform).
        loss_max: Upper clip of the per-sample losses.
    """

    reads_all_rounds = False  # each candidate is scored on the new round only

    def __init__(
        self,
        candidates: Sequence[nn.Module] | None = None,
        eta: float = 1.0,
        loss_max: float = 10.0,
    ) -> None:
        super().__init__()
        if not eta >= 0:
            raise ValueError(f"eta must be non-negative, got {eta}; see Hedge.tuned_eta.")
        if not loss_max > 0:
            raise ValueError(f"loss_max must be positive, got {loss_max}.")
        if candidates is not None and len(candidates) == 0:
            raise ValueError("Hedge needs at least one candidate policy; got an empty sequence.")
        self.candidates: list[nn.Module] | None = None if candidates is None else list(candidates)
        self.eta = float(eta)
        self.loss_max = float(loss_max)
        self.cumulative_losses = np.zeros(0)
        self.weights = np.zeros(0)

    @staticmethod
    def tuned_eta(n_candidates: int, n_rounds: int, loss_max: float = 10.0) -> float:
        """``sqrt(8 ln K / T) / loss_max``: the rate minimising the regret bound for T rounds."""
        return math.sqrt(8.0 * math.log(max(n_candidates, 2)) / max(n_rounds, 1)) / loss_max

    def setup(
        self,
        policy: nn.Module,
        optimizer: torch.optim.Optimizer | None = None,
        device: torch.device | str = "cpu",
        seed: int | None = None,
        loss_fn: LossFunction | None = None,
    ) -> None:
        """Attach to the mixture policy and give it uniform weights.

        Args:
            policy: The trainer's policy: a :class:`~dagger_gym.policies.WeightedMixture`
                (``components`` and ``set_weights(weights)``).
            optimizer: Ignored (Hedge takes no gradient steps).
            device: Where batches go (the candidates are moved there).
            seed: Unused (Hedge is deterministic given the losses).
            loss_fn: Per-sample loss scoring each candidate.

        Raises:
            TypeError: If ``policy`` is not a :class:`~dagger_gym.policies.WeightedMixture`.
        """
        if not isinstance(policy, WeightedMixture):
            raise TypeError(
                f"Hedge trains a mixture of fixed policies, but {type(policy).__name__} has no "
                "set_weights(weights) and components; use dagger_gym.policies.MixturePolicy as "
                "the policy."
            )
        super().setup(policy, optimizer, device, seed, loss_fn)
        if self.candidates is None:
            self.candidates = list(policy.components)
        for candidate in self.candidates:
            candidate.to(self.device)
        n = len(self.candidates)
        self.cumulative_losses = np.zeros(n)
        self.weights = np.full(n, 1.0 / n)
        policy.set_weights(self.weights.tolist())

    def _policy(self) -> nn.Module:
        if self.policy is None or self.candidates is None:
            raise RuntimeError("Hedge is not attached to a policy: the trainer calls setup().")
        return self.policy

    def _mixture(self) -> WeightedMixture:
        policy = self._policy()
        assert isinstance(policy, WeightedMixture)  # setup() accepts nothing else
        return policy

    def candidate_sample_losses(
        self, dataset: AggregatedDataset, indices: np.ndarray
    ) -> np.ndarray:
        """Each candidate's clipped per-sample losses on ``indices``, shape (K, len(indices))."""
        self._policy()
        assert self.candidates is not None
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        out = np.empty((len(self.candidates), len(indices)), dtype=np.float64)
        modes = [c.training for c in self.candidates]
        for candidate in self.candidates:
            candidate.train(False)
        try:
            with torch.no_grad():
                for start in range(0, len(indices), _SCORING_CHUNK):
                    chunk = indices[start : start + _SCORING_CHUNK]
                    order = np.argsort(chunk, kind="stable")
                    batch = self._batch(dataset, chunk[order], sort=False)
                    for k, candidate in enumerate(self.candidates):
                        losses = self.loss_fn(candidate, batch).clamp(0.0, self.loss_max)
                        out[k, start + order] = losses.double().cpu().numpy()
        finally:
            for candidate, mode in zip(self.candidates, modes, strict=True):
                candidate.train(mode)
        return out

    def candidate_losses(self, dataset: AggregatedDataset, indices: np.ndarray) -> np.ndarray:
        """Each candidate's weighted mean clipped loss on ``indices``, shape (K,)."""
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        weights = np.asarray(dataset.weights[indices], dtype=np.float64)
        losses = self.candidate_sample_losses(dataset, indices)
        return losses @ weights / max(float(weights.sum()), 1e-12)

    def sample_losses(self, dataset: AggregatedDataset, indices: np.ndarray) -> np.ndarray:
        """The mixture's expected clipped loss ``sum_k w_k l_k(x)`` on each sample of ``indices``.

        A mixture has no loss of its own (``MixturePolicy.imitation_loss`` raises), so the
        trainer's online loss, regret estimate and stability metric come from the candidates'
        losses under the current weights; :meth:`mean_loss` (inherited) is their weighted mean.
        Before :meth:`update` this is Hedge's online loss of the round.

        Args:
            dataset: The dataset.
            indices: The samples to score.

        Returns:
            A float64 array of ``len(indices)`` losses, in the order of ``indices``.
        """
        return self.weights @ self.candidate_sample_losses(dataset, indices)

    def update(
        self, dataset: AggregatedDataset, new_indices: np.ndarray, round_number: int
    ) -> dict[str, float]:
        """Score the candidates on D_i, accumulate, and reweight the mixture.

        Returns:
            ``train_loss`` (the new mixture's expected clipped loss on D_i),
            ``hedge_weight_max`` and ``hedge_best`` (the index of the heaviest candidate).
        """
        mixture = self._mixture()
        if len(new_indices) == 0:
            losses = np.zeros(len(self.weights))
        else:
            losses = self.candidate_losses(dataset, np.asarray(new_indices))
        self.cumulative_losses = self.cumulative_losses + losses
        logits = -self.eta * (self.cumulative_losses - self.cumulative_losses.min())
        weights = np.exp(logits)
        self.weights = weights / weights.sum()
        mixture.set_weights(self.weights.tolist())
        return {
            "train_loss": float(self.weights @ losses),
            "hedge_weight_max": float(self.weights.max()),
            "hedge_best": float(self.weights.argmax()),
        }

    def hyperparameters(self) -> dict[str, Any]:
        """The constructor arguments, except the candidates (modules, saved with the policy)."""
        return {"eta": self.eta, "loss_max": self.loss_max}
