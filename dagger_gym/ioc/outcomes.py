"""A learned model of how moves turn out: Dirichlet counts per (context, action) (§5.3).

The rover's physics is a distribution over outcomes (as intended, slip left, slip right,
stall) per terrain and action. This model keeps the counts of each and predicts their
posterior mean under a symmetric Dirichlet prior ``prior``: Follow-the-Regularized-Leader on
the log loss, whose online loss (the mean negative log likelihood of a round's new outcomes
before the update) is what Algorithm 5.4's analysis charges.
"""

from __future__ import annotations

import numpy as np

__all__ = ["OutcomeModel"]


class OutcomeModel:
    """P(outcome | context, action) from counts and a symmetric Dirichlet prior.

    Args:
        n_contexts: Contexts (terrains).
        n_actions: Actions.
        n_outcomes: Outcomes.
        prior: The Dirichlet prior's count on every outcome (> 0).

    Raises:
        ValueError: For sizes under 1 or a prior that is not positive.
    """

    def __init__(
        self, n_contexts: int, n_actions: int, n_outcomes: int, prior: float = 1.0
    ) -> None:
        if min(n_contexts, n_actions, n_outcomes) < 1:
            raise ValueError("an outcome model needs at least one context, action and outcome.")
        if not prior > 0:
            raise ValueError(f"prior must be a positive count, got {prior!r}; e.g. 1.0.")
        self.prior = float(prior)
        self.counts = np.zeros((n_contexts, n_actions, n_outcomes))

    def probabilities(self) -> np.ndarray:
        """The posterior mean (contexts, actions, outcomes)."""
        total = self.counts + self.prior
        return np.asarray(total / total.sum(axis=2, keepdims=True))

    def _checked(
        self, contexts: np.ndarray, actions: np.ndarray, outcomes: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        arrays = [np.asarray(a, dtype=np.int64).reshape(-1) for a in (contexts, actions, outcomes)]
        if len({len(a) for a in arrays}) != 1:
            raise ValueError("contexts, actions and outcomes must have one length.")
        for array, size, name in zip(
            arrays, self.counts.shape, ("context", "action", "outcome"), strict=True
        ):
            if len(array) and (array.min() < 0 or array.max() >= size):
                raise ValueError(f"a {name} index is outside [0, {size}).")
        return arrays[0], arrays[1], arrays[2]

    def update(self, contexts: np.ndarray, actions: np.ndarray, outcomes: np.ndarray) -> None:
        """Add observed outcomes (the leader is the new posterior mean)."""
        c, a, o = self._checked(contexts, actions, outcomes)
        np.add.at(self.counts, (c, a, o), 1.0)

    def log_loss(self, contexts: np.ndarray, actions: np.ndarray, outcomes: np.ndarray) -> float:
        """The mean negative log likelihood of outcomes under the current model (nan if none)."""
        c, a, o = self._checked(contexts, actions, outcomes)
        if not len(c):
            return float("nan")
        return float(-np.mean(np.log(self.probabilities()[c, a, o])))

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The counts and the prior."""
        return {"counts": self.counts, "prior": np.array(self.prior)}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> OutcomeModel:
        """The model of :meth:`to_arrays`."""
        counts = np.asarray(arrays["counts"], dtype=np.float64)
        contexts, actions, outcomes = counts.shape
        model = cls(contexts, actions, outcomes, prior=float(arrays["prior"]))
        model.counts = counts.copy()
        return model
