"""SafeDAgger (Zhang & Cho, AAAI 2017): a safety classifier decides, step by step, who drives."""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.trainers.gated.base import GatedDAgger
from dagger_gym.trainers.gated.safety import DiscrepancyClassifier

__all__ = ["SafeDAgger"]


class SafeDAgger(GatedDAgger):
    """SafeDAgger: the expert acts (and labels) wherever the safety classifier predicts an error.

    The safety policy pi_safe(s) predicts whether the learner's action at s is more than
    ``disagreement_threshold`` from the expert's (:class:`~dagger_gym.trainers.gated.safety.
    DiscrepancyClassifier`); at each step where P(error) exceeds ``safety_threshold`` the
    expert acts, and only those states are labelled and aggregated (Zhang & Cho, Algorithm 1,
    with the reference's Algorithm 4.1 as the outer loop). There is no hysteresis: the gate
    decides afresh at every step (``hand_back=None``). The first round after the expert's
    demonstrations is DAgger's (the learner drives, every state is labelled): the classifier
    learns where the learner errs from the learner's own states, measured before the policy is
    refitted on them.

    Args:
        policy: ``"MlpPolicy"``, ``"MultiInputPolicy"``, ``"CnnPolicy"`` or a policy class.
        env: An env id, a Gymnasium env or a VecEnv.
        expert: The expert (default: the one dagger-gym ships for the task).
        safety_threshold: The P(error) above which the expert takes over.
        classifier_steps: Adam steps of the classifier's refit per round.
        **kwargs: See :class:`~dagger_gym.trainers.gated.base.GatedDAgger`.

    Example:
        >>> from dagger_gym.trainers import SafeDAgger
        >>> model = SafeDAgger("MlpPolicy", "CartPole-v1", steps_per_round=500).learn(2_000)
    """

    gate_reasons = ("safety",)

    def __init__(
        self,
        policy: Any,
        env: Any,
        expert: Any = None,
        safety_threshold: float = 0.5,
        classifier_steps: int = 500,
        **kwargs: Any,
    ) -> None:
        kwargs.setdefault("hand_back", None)
        self.safety_threshold = float(safety_threshold)
        self.classifier_steps = int(classifier_steps)
        self._classifier: DiscrepancyClassifier | None = None
        super().__init__(policy, env, expert, **kwargs)

    @property
    def classifier(self) -> DiscrepancyClassifier:
        """The discrepancy classifier (built on first use: a loaded model starts a new one)."""
        if self._classifier is None:
            self._classifier = DiscrepancyClassifier(
                self.observation_space,
                self.action_space,
                self.disagreement_threshold,
                self.classifier_steps,
                0 if self.seed is None else self.seed,
            )
        return self._classifier

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_classifier"]

    def _gate_ready(self) -> bool:
        return self._classifier is not None and self._classifier.model is not None

    def _gate(self, obs: Any, learner: np.ndarray) -> dict[str, np.ndarray]:
        return {"safety": self.classifier.probability(obs) > self.safety_threshold}

    def _before_update(self, new_indices: np.ndarray) -> dict[str, float]:
        if self.expert_drives_round:  # the learner has not driven yet: nothing to measure
            return {}
        assert self.dataset is not None
        error_rate = self.classifier.measure(self.policy, self.dataset.get(new_indices))
        return {"learner_error_rate": error_rate}

    def _fit_gate(self, new_indices: np.ndarray) -> dict[str, float]:
        return {"classifier_loss": self.classifier.fit()}
