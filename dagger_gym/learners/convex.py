"""Exact Follow-the-Leader for convex policies (reference §3.1, §4.1).

With a loss strongly convex in the policy's parameters (a
:class:`~dagger_gym.policies.LinearPolicy`), the leader ``argmin_pi sum_i L_i(pi)`` over all
the rounds so far is unique, and Follow-the-Leader is no-regret at rate ``O(log N / N)``
(reference §3.1), which is what Theorems 4.1-4.3 need of DAgger's learner. :class:`ConvexFTL`
computes that leader each round to (near) convergence with full-batch L-BFGS, instead of
tracking it with minibatch steps as :class:`~dagger_gym.learners.WarmStartFTL` does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from dagger_gym.data import AggregatedDataset
from dagger_gym.learners.base import OnlineLearner
from dagger_gym.learners.losses import batch_to_torch

__all__ = ["ConvexFTL"]


class ConvexFTL(OnlineLearner):
    """Follow-the-Leader solved exactly: full-batch L-BFGS on the weighted mean loss over D.

    Each round minimises ``sum_j w_j loss_j(theta) / sum_j w_j`` over every sample of the
    aggregated dataset D with ``torch.optim.LBFGS`` (strong-Wolfe line search), warm-started
    from the current parameters. For a strongly convex objective the minimiser is unique, so
    the warm start changes only how fast it is reached, not the policy chosen (Algorithm 4.1's
    "train classifier on D" exactly). The full-batch loss and gradient are accumulated over
    chunks of ``chunk_size`` samples inside the L-BFGS closure, so memory stays bounded by one
    chunk's activations however large D grows.

    The optimizer given to :meth:`setup` is ignored: a fresh L-BFGS over
    ``policy.parameters()`` is made every round (L-BFGS's curvature pairs describe the previous
    round's objective). The learner works with any ``loss_fn``: the default imitation loss or,
    for the cost-sensitive reductions, :func:`~dagger_gym.learners.cost_sensitive_losses`. On
    non-convex policies (an MLP) it still runs, but finds a local minimum, not the leader.

    A hinge loss is not differentiable at its kinks; L-BFGS still decreases it reliably in
    practice, though it may stop on ``tolerance_change`` before the exact minimiser.

    Args:
        max_iter: L-BFGS iterations per round.
        tolerance_grad: Stop when the largest gradient component falls below this.
        tolerance_change: Stop when the objective or the step changes by less than this.
        history_size: L-BFGS memory (curvature pairs kept).
        chunk_size: Samples per chunk of the full-batch evaluation.
        fit_on: ``"all"`` (Follow-the-Leader on D) or ``"round"`` (the new round's data only:
            the per-round fit of SMILe's and SEARN's new components).
    """

    def __init__(
        self,
        max_iter: int = 100,
        tolerance_grad: float = 1e-7,
        tolerance_change: float = 1e-9,
        history_size: int = 20,
        chunk_size: int = 8192,
        fit_on: str = "all",
    ) -> None:
        super().__init__(batch_size=chunk_size, max_grad_norm=None)
        for name, value in (
            ("max_iter", max_iter),
            ("history_size", history_size),
            ("chunk_size", chunk_size),
        ):
            if value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value}.")
        if tolerance_grad < 0 or tolerance_change < 0:
            raise ValueError(
                f"The tolerances must be non-negative, got tolerance_grad={tolerance_grad} and "
                f"tolerance_change={tolerance_change}."
            )
        self.max_iter = int(max_iter)
        self.tolerance_grad = float(tolerance_grad)
        self.tolerance_change = float(tolerance_change)
        self.history_size = int(history_size)
        self.chunk_size = int(chunk_size)
        if fit_on not in ("all", "round"):
            raise ValueError(f"fit_on must be 'all' (D) or 'round' (D_i), got {fit_on!r}.")
        self.fit_on = fit_on

    @property
    def reads_all_rounds(self) -> bool:  # type: ignore[override]
        """Follow-the-Leader on D reads every round; ``fit_on="round"`` only the new one."""
        return self.fit_on == "all"

    def update(
        self, dataset: AggregatedDataset, new_indices: np.ndarray, round_number: int
    ) -> dict[str, float]:
        """Refit the policy to the minimiser of the weighted mean loss over all of D.

        Returns:
            ``train_loss`` (the objective at the new parameters), ``lbfgs_iterations`` and
            ``grad_max`` (the largest gradient component there: near 0 at convergence for
            smooth losses).

        Raises:
            RuntimeError: If the learner was not attached, or D has no positive weight.
        """
        policy = self._policy()
        params = [p for p in policy.parameters() if p.requires_grad]
        # Rounds are appended in order, so the round's samples are one contiguous slice.
        span = (0, len(dataset))
        if self.fit_on == "round" and len(new_indices):
            span = (int(new_indices.min()), int(new_indices.max()) + 1)
        total_weight = float(np.sum(dataset.weights[span[0] : span[1]], dtype=np.float64))
        if span[1] <= span[0] or not total_weight > 0:
            raise RuntimeError(
                "ConvexFTL has nothing to fit: the aggregated dataset is empty or its weights sum "
                "to zero. Collect at least one round with positive weights first."
            )
        optimizer = torch.optim.LBFGS(
            params,
            lr=1.0,
            max_iter=self.max_iter,
            tolerance_grad=self.tolerance_grad,
            tolerance_change=self.tolerance_change,
            history_size=self.history_size,
            line_search_fn="strong_wolfe",
        )

        def closure() -> torch.Tensor:
            optimizer.zero_grad(set_to_none=False)
            return self._objective(dataset, span, total_weight, backward=True)

        policy.train(True)
        try:
            optimizer.step(closure)
            final = closure()
        finally:
            policy.train(False)
        grads = [p.grad.abs().max() for p in params if p.grad is not None]
        state = optimizer.state[params[0]] if params else {}
        for p in params:
            p.grad = None
        return {
            "train_loss": float(final),
            "lbfgs_iterations": float(state.get("n_iter", 0)),
            "grad_max": float(torch.stack(grads).max()) if grads else 0.0,
        }

    def _objective(
        self,
        dataset: AggregatedDataset,
        span: tuple[int, int],
        total_weight: float,
        backward: bool,
    ) -> torch.Tensor:
        """Weighted mean loss over ``span``, accumulating gradients chunk by chunk."""
        policy = self._policy()
        total = torch.zeros((), device=self.device)
        for start in range(span[0], span[1], self.chunk_size):
            stop = min(start + self.chunk_size, span[1])
            batch = batch_to_torch(dataset.get(slice(start, stop)), self.device)
            with torch.set_grad_enabled(backward):
                losses = self.loss_fn(policy, batch)
                loss = (losses * batch["weights"]).sum() / total_weight
            if backward:
                loss.backward()
            total = total + loss.detach()
        return total

    def hyperparameters(self) -> dict[str, Any]:
        """The constructor arguments (batch size and clipping do not apply to L-BFGS)."""
        return {
            "max_iter": self.max_iter,
            "tolerance_grad": self.tolerance_grad,
            "tolerance_change": self.tolerance_change,
            "history_size": self.history_size,
            "chunk_size": self.chunk_size,
            "fit_on": self.fit_on,
        }
