"""A classifier of where the learner errs, from the state alone (SafeDAgger, LazyDAgger).

The target of a labelled state s is whether the learner's action there is far from the
expert's, ``action_discrepancy(pi(s), pi*(s)) > tau``. It is measured with the policy that was
current when s was labelled, *before* that policy was refitted on s (Zhang & Cho 2017 train the
safety policy on data the policy was not fitted to; here each round's new states are that data,
so no label is held out of the policy's fit). The classifier is refitted on every such pair so
far at each round's end. Until its first fit the trainers label the learner's states as DAgger
does (``GatedDAgger._gate_ready``), and the classifier predicts an error everywhere.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.policies.lean import predict_actions
from dagger_gym.trainers.gated.models import BinaryMLP, flat_observations
from dagger_gym.trainers.imitation.accounting import action_discrepancy

__all__ = ["DiscrepancyClassifier"]


class DiscrepancyClassifier:
    """P(the learner's action is far from the expert's | s), fitted round by round.

    Args:
        observation_space: The trainer's observation space.
        action_space: The trainer's action space.
        threshold: tau: a discrepancy above it is an error.
        steps: Adam steps per refit.
        seed: Seed of the classifier.
    """

    def __init__(
        self,
        observation_space: Any,
        action_space: Any,
        threshold: float,
        steps: int = 500,
        seed: int = 0,
    ) -> None:
        self.observation_space = observation_space
        self.action_space = action_space
        self.threshold = threshold
        self.steps = steps
        self.seed = seed
        self.model: BinaryMLP | None = None
        self.features: list[np.ndarray] = []
        self.targets: list[np.ndarray] = []

    def measure(self, policy: Any, batch: dict[str, Any]) -> float:
        """Add a round's labelled states, scored with ``policy`` before it is refitted on them.

        Returns:
            The fraction of those states where the learner erred.
        """
        learner = predict_actions(policy, batch["obs"])
        errs = action_discrepancy(self.action_space, batch["actions"], learner) > self.threshold
        self.features.append(flat_observations(self.observation_space, batch["obs"]))
        self.targets.append(errs.astype(np.float32))
        return float(errs.mean()) if len(errs) else 0.0

    def fit(self) -> float:
        """Refit on every pair so far; returns the training loss (NaN without data)."""
        if not self.features:
            return float("nan")
        features = np.concatenate(self.features)
        if self.model is None:
            self.model = BinaryMLP(features.shape[1], seed=self.seed)
        return self.model.fit(features, np.concatenate(self.targets), self.steps)

    def probability(self, obs: Any) -> np.ndarray:
        """P(error) per observation of the batch (1 before the first fit)."""
        if self.model is None:
            return np.ones(len(flat_observations(self.observation_space, obs)))
        return self.model.probability(flat_observations(self.observation_space, obs))
