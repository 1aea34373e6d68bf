"""Gradient-based no-regret learners: FTL, warm-started FTL, FTRL, online gradient descent.

Reference §3.1: Follow-the-Leader picks the best policy in hindsight on all losses so far and
is no-regret for strongly convex losses; Follow-the-Regularized-Leader adds a fixed regulariser
and is no-regret for convex ones; online gradient descent takes a step on the newest loss only.
"""

from __future__ import annotations

import functools
import math
import operator
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.policies import BaseModel
from torch import nn

from dagger_gym.data import AggregatedDataset
from dagger_gym.learners.base import OnlineLearner

__all__ = ["FTRL", "FollowTheLeader", "OnlineGradientDescent", "WarmStartFTL"]


class WarmStartFTL(OnlineLearner):
    """Warm-started Follow-the-Leader: the default learner.

    Each round continues training the current policy on minibatches drawn uniformly from all
    of D. The policy tracks the leader (the minimiser of the aggregate loss, reference §3.1)
    without a refit, so the cost of a round is bounded, not growing with |D| as with
    :class:`FollowTheLeader`.

    How many steps a round takes:

    - ``gradient_steps=N``: N, every round.
    - left out (the default): ``max_epochs`` passes' worth of minibatches over D
      (``ceil(max_epochs * |D| / batch_size)``), at least 300 and at most 1,000
      (:attr:`AUTO_STEPS`). A thousand steps of 64 on the 500 labels of a first round are
      128 passes over them; the schedule spends the time where D is large. On CartPole
      (3 seeds x 10 rounds of 500 labels, ``benchmarks/default_speed.py``) it takes 4,731
      steps where 1,000 a round took 10,000, and every seed is at the expert's 500 from round
      2 on, as with 1,000 a round; round 1 alone scores lower.

    The steps taken are logged with the round's metrics (``dagger/gradient_steps``).

    Args:
        gradient_steps: Gradient steps per round (``None``: the schedule above).
        batch_size: Minibatch size.
        max_grad_norm: Gradient clipping.
        max_epochs: Passes over D of the schedule (default 10); only without
            ``gradient_steps``.

    Raises:
        ValueError: For a non-positive count, or ``max_epochs`` with ``gradient_steps``.
    """

    AUTO_STEPS: tuple[int, int] = (300, 1000)
    """The fewest and most steps a round takes when ``gradient_steps`` is left out."""
    AUTO_EPOCHS: float = 10.0
    """The passes over D of that schedule when ``max_epochs`` is left out too."""

    def __init__(
        self,
        gradient_steps: int | None = None,
        batch_size: int = 64,
        max_grad_norm: float | None = 10.0,
        max_epochs: float | None = None,
    ) -> None:
        super().__init__(batch_size=batch_size, max_grad_norm=max_grad_norm)
        if gradient_steps is not None and gradient_steps < 1:
            raise ValueError(
                f"gradient_steps must be a positive integer (or None for the default "
                f"schedule), got {gradient_steps}."
            )
        if max_epochs is not None:
            if gradient_steps is not None:
                raise ValueError(
                    f"max_epochs sets the steps of a round from |D|, and gradient_steps="
                    f"{gradient_steps} fixes them: pass one of the two."
                )
            if not max_epochs > 0:
                raise ValueError(f"max_epochs must be a positive number, got {max_epochs}.")
        self.gradient_steps = gradient_steps
        self.max_epochs = max_epochs

    def steps_for(self, n_samples: int) -> int:
        """The gradient steps a round takes on a dataset of ``n_samples`` samples."""
        if self.gradient_steps is not None:
            return self.gradient_steps
        epochs = self.AUTO_EPOCHS if self.max_epochs is None else self.max_epochs
        fewest, most = self.AUTO_STEPS
        return min(most, max(fewest, math.ceil(epochs * n_samples / self.batch_size)))

    def update(
        self, dataset: AggregatedDataset, new_indices: np.ndarray, round_number: int
    ) -> dict[str, float]:
        """Continue training on all of D for :meth:`steps_for` ``(|D|)`` steps."""
        pool = np.arange(len(dataset))
        steps = self.steps_for(len(dataset))
        loss = self._gradient_steps(dataset, pool, steps)
        return {"train_loss": loss, "gradient_steps": float(steps)}

    def hyperparameters(self) -> dict[str, Any]:
        """The constructor arguments."""
        return {
            **super().hyperparameters(),
            "gradient_steps": self.gradient_steps,
            "max_epochs": self.max_epochs,
        }


class FollowTheLeader(OnlineLearner):
    """Follow-the-Leader: refit from scratch on all of D every round (Algorithm 4.1 verbatim).

    The policy is re-initialised (fresh random weights and optimizer state) and trained for
    ``n_epochs`` passes over the aggregated dataset, so a round's cost grows linearly with |D|
    (and a run's quadratically): the baseline that :class:`WarmStartFTL` improves on.

    Args:
        n_epochs: Passes over D per round.
        batch_size: Minibatch size.
        max_grad_norm: Gradient clipping.
    """

    def __init__(
        self, n_epochs: int = 10, batch_size: int = 64, max_grad_norm: float | None = 10.0
    ) -> None:
        super().__init__(batch_size=batch_size, max_grad_norm=max_grad_norm)
        if n_epochs < 1:
            raise ValueError(f"n_epochs must be a positive integer, got {n_epochs}.")
        self.n_epochs = n_epochs

    def update(
        self, dataset: AggregatedDataset, new_indices: np.ndarray, round_number: int
    ) -> dict[str, float]:
        """Re-initialise the policy and fit it on all of D."""
        self._reinitialise()
        pool = np.arange(len(dataset))
        return {"train_loss": self._epochs(dataset, pool, self.n_epochs)}

    def _reinitialise(self) -> None:
        policy = self._policy()
        optimizer = self._optimizer()
        if isinstance(policy, BaseModel):  # an SB3 policy: rebuilt from its constructor arguments
            fresh = type(policy)(**policy._get_constructor_parameters()).to(self.device)
            policy.load_state_dict(fresh.state_dict())
        else:
            for module in policy.modules():
                reset = getattr(module, "reset_parameters", None)
                if callable(reset):
                    reset()
        optimizer.state.clear()

    def hyperparameters(self) -> dict[str, Any]:
        """The constructor arguments."""
        return {**super().hyperparameters(), "n_epochs": self.n_epochs}


class FTRL(WarmStartFTL):
    """Follow-the-Regularized-Leader with the regulariser ``reg * ||theta - theta_0||^2``.

    Minimises the mean of the round losses plus ``R(theta) / n_rounds`` — the FTRL objective
    sum_i L_i(theta) + R(theta)/eta divided by the number of rounds — warm-started like
    :class:`WarmStartFTL`. ``theta_0`` is the policy when the learner was attached.

    Args:
        reg: Strength of the quadratic regulariser.
        gradient_steps: Gradient steps per round (``None``: :class:`WarmStartFTL`'s schedule).
        batch_size: Minibatch size.
        max_grad_norm: Gradient clipping.
        max_epochs: Passes over D of that schedule; only without ``gradient_steps``.
    """

    def __init__(
        self,
        reg: float = 1e-2,
        gradient_steps: int | None = None,
        batch_size: int = 64,
        max_grad_norm: float | None = 10.0,
        max_epochs: float | None = None,
    ) -> None:
        super().__init__(gradient_steps, batch_size, max_grad_norm, max_epochs)
        if reg < 0:
            raise ValueError(f"reg must be non-negative, got {reg}.")
        self.reg = reg
        self._anchor: list[torch.Tensor] = []

    def setup(self, policy: nn.Module, *args: Any, **kwargs: Any) -> None:
        """Attach, and remember the parameters the regulariser pulls toward."""
        super().setup(policy, *args, **kwargs)
        self._anchor = [p.detach().clone() for p in policy.parameters()]

    def update(
        self, dataset: AggregatedDataset, new_indices: np.ndarray, round_number: int
    ) -> dict[str, float]:
        """Warm-started steps on all of D with the regulariser scaled by 1 / round."""
        policy = self._policy()
        scale = self.reg / max(round_number, 1)

        def penalty() -> torch.Tensor:
            # Summed from the first distance, not from sum()'s int 0 (the same additions).
            distances = (
                ((p - a) ** 2).sum() for p, a in zip(policy.parameters(), self._anchor, strict=True)
            )
            return scale * functools.reduce(operator.add, distances)

        pool = np.arange(len(dataset))
        steps = self.steps_for(len(dataset))
        loss = self._gradient_steps(dataset, pool, steps, penalty)
        return {"train_loss": loss, "gradient_steps": float(steps)}

    def hyperparameters(self) -> dict[str, Any]:
        """The constructor arguments."""
        return {**super().hyperparameters(), "reg": self.reg}


class OnlineGradientDescent(OnlineLearner):
    """Online gradient descent: train on the new round's data D_i only.

    The step size decays as ``1 / sqrt(round)`` (the classical no-regret schedule for convex
    losses); old rounds are never revisited, so memory of them lives only in the weights.

    Args:
        gradient_steps: Gradient steps per round, on D_i.
        batch_size: Minibatch size.
        max_grad_norm: Gradient clipping.
        decay: Whether to scale the learning rate by ``1 / sqrt(round)``.
    """

    reads_all_rounds = False

    def __init__(
        self,
        gradient_steps: int = 500,
        batch_size: int = 64,
        max_grad_norm: float | None = 10.0,
        decay: bool = True,
    ) -> None:
        super().__init__(batch_size=batch_size, max_grad_norm=max_grad_norm)
        if gradient_steps < 1:
            raise ValueError(f"gradient_steps must be a positive integer, got {gradient_steps}.")
        self.gradient_steps = gradient_steps
        self.decay = decay

    def update(
        self, dataset: AggregatedDataset, new_indices: np.ndarray, round_number: int
    ) -> dict[str, float]:
        """Gradient steps on the new round's samples, with the decayed step size."""
        optimizer = self._optimizer()
        base_rates = [group["lr"] for group in optimizer.param_groups]
        if self.decay:
            for group, rate in zip(optimizer.param_groups, base_rates, strict=True):
                group["lr"] = rate / np.sqrt(max(round_number, 1))
        try:
            loss = self._gradient_steps(dataset, new_indices, self.gradient_steps)
        finally:
            for group, rate in zip(optimizer.param_groups, base_rates, strict=True):
                group["lr"] = rate
        return {"train_loss": loss}

    def hyperparameters(self) -> dict[str, Any]:
        """The constructor arguments."""
        return {
            **super().hyperparameters(),
            "gradient_steps": self.gradient_steps,
            "decay": self.decay,
        }
