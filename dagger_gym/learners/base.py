"""The no-regret online learner of the reduction (reference §3.1, §4.1).

DAgger is Follow-the-Leader over rounds: round i's loss is the policy's imitation loss on the
states D_i that round visited, and pi_(i+1) is chosen by an online learner from the losses so
far. The trainer hands the learner the aggregated dataset and the indices of the new round; the
learner decides which samples to fit and how (refit, warm start, regularise, or one gradient
pass), so that any no-regret learner can sit inside the reduction and the trainer never knows
which one it holds.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from torch import nn

from dagger_gym.data import AggregatedDataset
from dagger_gym.learners.batches import DatasetTensors
from dagger_gym.learners.losses import imitation_losses

__all__ = ["LossFunction", "OnlineLearner", "use_fused_kernel"]

LossFunction = Callable[[nn.Module, dict[str, Any]], torch.Tensor]
"""Per-sample losses of a policy on a batch of torch tensors (``obs``, ``actions``, ...)."""

_SCORING_CHUNK = 4096
"""Samples per forward pass when scoring without gradients."""

_FUSABLE = (torch.optim.Adam, torch.optim.AdamW)
"""Optimizers whose fused kernel computes the same update as their per-tensor loop."""


@functools.cache
def _fused_supported(device_type: str, dtype: torch.dtype) -> bool:
    """Whether this torch has a fused Adam kernel for parameters of that device and dtype."""
    try:
        torch.optim.Adam(
            [torch.zeros(1, device=device_type, dtype=dtype, requires_grad=True)], fused=True
        )
    except (RuntimeError, ValueError, TypeError):  # older torch, or no kernel for the device
        return False
    return True


def use_fused_kernel(optimizer: torch.optim.Optimizer) -> torch.optim.Optimizer:
    """Switch an Adam or AdamW optimizer left at torch's default kernel to the fused one.

    The fused kernel updates every parameter in one call instead of a Python loop of small
    tensor operations: on the CartPole MLP it takes an Adam step from 0.40 ms to 0.10 ms, a
    third of a gradient step (measured in ``benchmarks/default_speed.py``'s runs). The update
    is the same Adam update (to float rounding). The optimizer is changed in place, so that
    the policy's ``optimizer`` (saved with the model) is the one stepped. Left alone: other
    optimizers, a kernel the user chose (``foreach`` or ``fused`` set), differentiable or
    capturable ones, and parameters no fused kernel of this torch supports.

    Args:
        optimizer: The policy's optimizer.

    Returns:
        The same optimizer.
    """
    if type(optimizer) not in _FUSABLE:
        return optimizer
    for group in optimizer.param_groups:
        if group.get("fused") or group.get("foreach") is not None:
            return optimizer
        if group.get("differentiable") or group.get("capturable"):
            return optimizer
        for parameter in group["params"]:
            if not parameter.is_floating_point() or not _fused_supported(
                parameter.device.type, parameter.dtype
            ):
                return optimizer
    for group in optimizer.param_groups:
        group["fused"] = True
    optimizer.defaults["fused"] = True
    return optimizer


class OnlineLearner(ABC):
    """Chooses the next policy from the aggregated data: one round of online learning.

    Args:
        batch_size: Minibatch size of the gradient steps.
        max_grad_norm: Gradient clipping (``None`` for none).

    Attributes:
        reads_all_rounds: Whether :meth:`update` trains on all of D (Follow-the-Leader and its
            variants) rather than on the new round's data alone. Data given to a trainer
            before its first round (``load_dataset`` on a new trainer: a warm start) reaches
            the policy only through a learner that reads all rounds.
    """

    reads_all_rounds: bool = True

    def __init__(self, batch_size: int = 64, max_grad_norm: float | None = 10.0) -> None:
        if batch_size < 1:
            raise ValueError(f"batch_size must be a positive integer, got {batch_size}.")
        self.batch_size = batch_size
        self.max_grad_norm = max_grad_norm
        self.policy: nn.Module | None = None
        self.optimizer: torch.optim.Optimizer | None = None
        self.loss_fn: LossFunction = imitation_losses
        self.device = torch.device("cpu")
        self.rng = np.random.default_rng(0)
        self._tensors = DatasetTensors()

    def setup(
        self,
        policy: nn.Module,
        optimizer: torch.optim.Optimizer | None,
        device: torch.device | str = "cpu",
        seed: int | None = None,
        loss_fn: LossFunction | None = None,
    ) -> None:
        """Attach the learner to the policy it trains.

        Args:
            policy: The policy (an SB3 ``BasePolicy`` or any module ``loss_fn`` understands).
            optimizer: Its optimizer (None for learners that build their own, like ConvexFTL).
                An Adam or AdamW left at torch's default kernel is switched to the fused
                one (:func:`use_fused_kernel`).
            device: Where batches go.
            seed: Seed of the minibatch sampling.
            loss_fn: Per-sample loss; default: negative log-likelihood of the expert's action.
        """
        self.policy = policy
        self.optimizer = None if optimizer is None else use_fused_kernel(optimizer)
        self.device = torch.device(device)
        self.rng = np.random.default_rng(seed)
        if loss_fn is not None:
            self.loss_fn = loss_fn

    # ------------------------------------------------------------------ the online step
    @abstractmethod
    def update(
        self, dataset: AggregatedDataset, new_indices: np.ndarray, round_number: int
    ) -> dict[str, float]:
        """Choose pi_(i+1) after round ``round_number`` added ``new_indices`` to ``dataset``.

        Args:
            dataset: The aggregated dataset D (including the new round).
            new_indices: Indices of D_i, the samples of the round just collected.
            round_number: i, 1-based.

        Returns:
            Statistics to log (at least ``train_loss``: the mean loss of the last steps).
        """

    # ------------------------------------------------------------------ losses
    def sample_losses(self, dataset: AggregatedDataset, indices: np.ndarray) -> np.ndarray:
        """Per-sample losses of the current policy on ``indices``, without gradients.

        The losses of one policy on a round's new samples, before and after an update, give
        the online-stability metric of reference §4.4 (Definition 4.1). Scored in chunks of
        4096 in eval mode; a loss that normalises by its batch (the cost-sensitive one) is
        normalised per chunk, as in :meth:`mean_loss`.

        Args:
            dataset: The dataset.
            indices: The samples to score (any order; repeats allowed).

        Returns:
            A float64 array of ``len(indices)`` losses, in the order of ``indices``
            (unweighted: :meth:`mean_loss` is their mean weighted by ``dataset.weights``).
        """
        policy = self._policy()
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        out = np.empty(len(indices), dtype=np.float64)
        was_training = policy.training
        policy.train(False)
        try:
            with torch.no_grad():
                for start in range(0, len(indices), _SCORING_CHUNK):
                    chunk = indices[start : start + _SCORING_CHUNK]
                    order = np.argsort(chunk, kind="stable")
                    losses = self.loss_fn(policy, self._batch(dataset, chunk[order], sort=False))
                    out[start + order] = losses.detach().cpu().double().numpy()
        finally:
            policy.train(was_training)
        return out

    def mean_loss(self, dataset: AggregatedDataset, indices: np.ndarray | None = None) -> float:
        """Weighted mean loss of the current policy on ``indices`` (default: all of D).

        Args:
            dataset: The dataset.
            indices: The samples to score.

        Returns:
            The mean of :meth:`sample_losses` weighted by the samples' weights (``nan`` for no
            samples).
        """
        if indices is None:
            indices = np.arange(len(dataset))
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        if len(indices) == 0:
            return float("nan")
        losses = self.sample_losses(dataset, indices)
        weights = np.asarray(dataset.weights[indices], dtype=np.float64)
        return float(losses @ weights / max(float(weights.sum()), 1e-12))

    # ------------------------------------------------------------------ helpers
    def _batch(
        self, dataset: AggregatedDataset, indices: np.ndarray, sort: bool = True
    ) -> dict[str, Any]:
        """Tensors of the samples ``indices``, sorted (memory order) unless ``sort=False``."""
        return self._tensors.batch(dataset, np.sort(indices) if sort else indices, self.device)

    def _policy(self) -> nn.Module:
        if self.policy is None:
            raise RuntimeError(
                f"{type(self).__name__} is not attached to a policy: the trainer calls setup()."
            )
        return self.policy

    def _optimizer(self) -> torch.optim.Optimizer:
        if self.optimizer is None:
            raise RuntimeError(
                f"{type(self).__name__} takes gradient steps and was attached without an "
                "optimizer: pass the policy's optimizer to setup()."
            )
        return self.optimizer

    def _gradient_steps(
        self,
        dataset: AggregatedDataset,
        pool: np.ndarray,
        n_steps: int,
        penalty: Callable[[], torch.Tensor] | None = None,
    ) -> float:
        """``n_steps`` minibatch steps on samples drawn uniformly from ``pool``.

        Returns:
            The mean loss over the last tenth of the steps (the end-of-round training loss).
        """
        policy = self._policy()
        step = self._stepper(policy, self._optimizer(), penalty)
        policy.train(True)
        tail = max(1, n_steps // 10)
        recent: list[torch.Tensor] = []
        size = min(self.batch_size, len(pool))
        for number in range(n_steps):
            indices = pool[self.rng.integers(0, len(pool), size=size)]
            loss = step(self._batch(dataset, indices))
            if number >= n_steps - tail:
                recent.append(loss)
        policy.train(False)
        return float(torch.stack(recent).double().mean()) if recent else float("nan")

    def _epochs(self, dataset: AggregatedDataset, pool: np.ndarray, n_epochs: int) -> float:
        """``n_epochs`` shuffled passes over ``pool``; returns the mean loss of the last pass."""
        policy = self._policy()
        step = self._stepper(policy, self._optimizer(), None)
        policy.train(True)
        last: list[torch.Tensor] = []
        for _ in range(n_epochs):
            order = self.rng.permutation(pool)
            last = [
                step(self._batch(dataset, order[start : start + self.batch_size]))
                for start in range(0, len(order), self.batch_size)
            ]
        policy.train(False)
        return float(torch.stack(last).double().mean()) if last else float("nan")

    def _stepper(
        self,
        policy: nn.Module,
        optimizer: torch.optim.Optimizer,
        penalty: Callable[[], torch.Tensor] | None,
    ) -> Callable[[dict[str, Any]], torch.Tensor]:
        """One gradient step on a batch; returns the batch's weighted mean loss (detached)."""
        # Listed once: policy.parameters() walks every submodule, a cost paid at each step.
        parameters = list(policy.parameters())
        max_grad_norm = self.max_grad_norm
        # One norm kernel over all gradients where torch has one for them (not a Python loop).
        foreach = all(p.device.type in ("cpu", "cuda") for p in parameters) or None

        def step(batch: dict[str, Any]) -> torch.Tensor:
            weights = batch["weights"]
            loss = (self.loss_fn(policy, batch) * weights).sum() / weights.sum().clamp_min(1e-12)
            objective = loss + penalty() if penalty is not None else loss
            optimizer.zero_grad(set_to_none=True)
            objective.backward()
            if max_grad_norm is not None:
                nn.utils.clip_grad_norm_(parameters, max_grad_norm, foreach=foreach)
            optimizer.step()
            return loss.detach()

        return step

    def state_for_saving(self) -> dict[str, Any]:
        """The learner's constructor arguments, recorded with a saved model."""
        return {"class": type(self).__name__, **self.hyperparameters()}

    def hyperparameters(self) -> dict[str, Any]:
        """The constructor arguments of this learner."""
        return {"batch_size": self.batch_size, "max_grad_norm": self.max_grad_norm}
