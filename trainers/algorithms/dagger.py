"""DAgger: Dataset Aggregation (reference Algorithm 4.1; Ross, Gordon & Bagnell 2011)."""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.trainers.algorithms.schedules import BetaSchedule, make_beta_schedule
from dagger_gym.trainers.imitation.base import ImitationAlgorithm

__all__ = ["DAgger"]


class DAgger(ImitationAlgorithm):
    """DAgger (Algorithm 4.1): run pi_i = beta_i pi* + (1 - beta_i) pi_hat_i, aggregate, refit.

    Round i collects ``steps_per_round`` steps in which, per env and per step, the expert's
    action is executed with probability beta_i and the learner's otherwise; every visited
    state is labelled with the expert's action and added to D; the online learner (by default
    warm-started Follow-the-Leader) then chooses pi_hat_(i+1) from D. The best round's policy
    on the evaluation env is returned.

    Args:
        policy: ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"`` or a policy class.
        env: An env id, a Gymnasium env or a VecEnv.
        expert: The expert (default: the one dagger-gym ships for the task).
        beta_schedule: ``"indicator"`` (beta_i = I(i = 1), the default and the reference's
            parameter-free variant), ``"exponential:p"`` (p^(i-1)), ``"linear:N"``, a number
            (constant beta), or a callable ``round -> beta``.
        **kwargs: See :class:`~dagger_gym.trainers.imitation.base.ImitationAlgorithm`.

    Example:
        >>> from dagger_gym.trainers import DAgger
        >>> model = DAgger("MlpPolicy", "CartPole-v1", steps_per_round=500).learn(2_000)
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        expert: Any = None,
        beta_schedule: str | float | BetaSchedule = "indicator",
        **kwargs: Any,
    ) -> None:
        self.beta_schedule = beta_schedule
        self._beta = make_beta_schedule(beta_schedule)
        super().__init__(policy, env, expert, **kwargs)

    replica_attributes = ("beta_schedule", "_beta")

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_beta"]

    def _setup_model(self) -> None:
        super()._setup_model()
        self._beta = make_beta_schedule(self.beta_schedule)

    @property
    def beta(self) -> float:
        """beta_i of the current round."""
        return self._beta(max(self._round, 1))

    def _behaviour_actions(self, obs: Any, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        beta = self.beta
        use_expert = self._uniform(len(labels)) < beta
        if use_expert.all():
            return labels, use_expert
        return self._mix(labels, self._learner_actions(obs), use_expert), use_expert

    def _update_policy(self, new_indices: np.ndarray) -> dict[str, float]:
        stats = super()._update_policy(new_indices)
        stats["beta"] = self.beta
        return stats
