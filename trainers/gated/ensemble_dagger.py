"""EnsembleDAgger (Menda, Driggs-Campbell & Kochenderfer, IROS 2019)."""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.trainers.gated.ensembles import EnsembleTrainer
from dagger_gym.trainers.imitation.accounting import action_discrepancy
from dagger_gym.trainers.imitation.base import ImitationAlgorithm

__all__ = ["EnsembleDAgger"]


class EnsembleDAgger(EnsembleTrainer, ImitationAlgorithm):  # type: ignore[misc]
    """EnsembleDAgger: the learner acts only where its ensemble is sure and agrees with the expert.

    The learner is a bootstrapped ensemble (:mod:`~dagger_gym.trainers.gated.ensembles`). At
    each step the expert's action is executed where the members' disagreement exceeds
    ``novelty_threshold`` (chi) or the ensemble's action is more than ``gate`` from the
    expert's (tau, :func:`~dagger_gym.trainers.imitation.accounting.action_discrepancy`), and
    the learner's elsewhere; as in DAgger every visited state is labelled and aggregated (Menda
    et al., Algorithm 1): the gate makes the learner's exploration safe, it does not save
    labels. Logged per round: ``dagger/takeover_fraction``.

    Args:
        policy: The members' policy (``"MlpPolicy"``, ``"MultiInputPolicy"``, ``"CnnPolicy"``).
        env: An env id, a Gymnasium env or a VecEnv.
        expert: The expert (default: the one dagger-gym ships for the task).
        n_members: Members of the ensemble.
        novelty_threshold: chi, on :meth:`~dagger_gym.policies.ensemble.EnsemblePolicy.
            disagreement`.
        gate: tau, the discrepancy above which the expert acts.
        **kwargs: See :class:`~dagger_gym.trainers.imitation.base.ImitationAlgorithm`.

    Example:
        >>> from dagger_gym.trainers import EnsembleDAgger
        >>> model = EnsembleDAgger("MlpPolicy", "CartPole-v1", steps_per_round=500).learn(2_000)
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        expert: Any = None,
        n_members: int = 5,
        novelty_threshold: float = 0.05,
        gate: float = 0.5,
        **kwargs: Any,
    ) -> None:
        policy = self._ensemble_init(type(self), policy, kwargs, n_members)
        self.n_members = n_members
        self.novelty_threshold = float(novelty_threshold)
        self.gate = float(gate)
        self.disagreement_threshold = self.gate
        self._takeovers = 0
        super().__init__(policy, env, expert, **kwargs)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_takeovers"]

    def _behaviour_actions(self, obs: Any, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._round <= 1:  # no learner yet: the expert's demonstrations
            self._takeovers += len(labels)
            return labels, np.ones(len(labels), dtype=bool)
        learner = self._learner_actions(obs)
        expert_acts = (self._novelty(obs) > self.novelty_threshold) | (
            action_discrepancy(self.action_space, labels, learner) > self.gate
        )
        self._takeovers += int(expert_acts.sum())
        return self._mix(labels, learner, expert_acts), expert_acts

    def _update_policy(self, new_indices: np.ndarray) -> dict[str, float]:
        stats = super()._update_policy(new_indices)
        stats["takeover_fraction"] = self._takeovers / max(len(new_indices), 1)
        self._takeovers = 0
        return stats
