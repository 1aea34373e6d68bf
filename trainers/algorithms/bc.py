"""Behavioural cloning: supervised imitation (reference §3.3; "Sup" in Figures 7, 8, 12)."""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.data import AggregatedDataset
from dagger_gym.data import check_compatible as check_dataset_fits
from dagger_gym.trainers.imitation.base import ImitationAlgorithm
from dagger_gym.trainers.loop.protocol import CollectedRound

__all__ = ["BC"]


class BC(ImitationAlgorithm):
    """Supervised learning on the expert's own trajectories (beta = 1 in every round).

    Each round runs the expert, labels what it visits (with its own actions) and refits the
    learner on all expert data so far: the baseline whose errors compound, up to T^2 epsilon
    mistakes over T steps (reference §4.1). :meth:`fit` trains from a dataset collected
    elsewhere (demonstrations), with no env steps at all.

    Args:
        policy: ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"`` or a policy class.
        env: An env id, a Gymnasium env or a VecEnv.
        expert: The expert (default: the one dagger-gym ships for the task).
        **kwargs: See :class:`~dagger_gym.trainers.imitation.base.ImitationAlgorithm`.
    """

    def __init__(self, policy: Any, env: Any, expert: Any = None, **kwargs: Any) -> None:
        super().__init__(policy, env, expert, **kwargs)

    def _behaviour_actions(self, obs: Any, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return labels, np.ones(len(labels), dtype=bool)

    def _update_policy(self, new_indices: np.ndarray) -> dict[str, float]:
        stats = super()._update_policy(new_indices)
        stats["beta"] = 1.0
        return stats

    def fit(self, dataset: AggregatedDataset | Any, n_updates: int = 1) -> BC:
        """Train on a given dataset of (observation, expert action) pairs, with no env steps.

        The dataset becomes this trainer's D; each of the ``n_updates`` counts as a round
        (one learner update, evaluation, logging and best-policy selection).

        Args:
            dataset: Demonstrations, in this trainer's observation and action spaces: an
                :class:`~dagger_gym.data.AggregatedDataset`, a ``minari.MinariDataset`` or the
                id of a local Minari dataset (``pip install "dagger-gym[minari]"``).
            n_updates: Learner updates (rounds) to run.

        Returns:
            self.
        """
        if not isinstance(dataset, AggregatedDataset):  # a minari.MinariDataset or a Minari id
            dataset = AggregatedDataset.from_minari(
                dataset, self.observation_space, self.action_space
            )
        if len(dataset) == 0:
            raise ValueError("BC.fit got an empty dataset: collect or load demonstrations first.")
        check_dataset_fits(
            dataset,
            self.observation_space,
            self.action_space,
            source="The dataset given to BC.fit",
        )
        if n_updates < 1:
            raise ValueError(f"n_updates must be at least 1, got {n_updates}.")
        self.dataset = dataset
        if not self._custom_logger:
            from stable_baselines3.common.utils import configure_logger

            self._logger = configure_logger(self.verbose, self.tensorboard_log, "BC", True)
        given = CollectedRound(rows=None, completed=True)
        for _ in range(n_updates):
            self._round += 1
            self._finish_round(np.arange(len(dataset)), given, log_interval=1)
        if self.return_best:
            self.best.restore(self._restore_policy)
        return self
