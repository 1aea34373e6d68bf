"""AggreVaTe: aggregate values to imitate (Ross & Bagnell 2014, beyond the reference)."""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.trainers.dagger import DAgger
from dagger_gym.trainers.rollouts import ClonedRollouts

__all__ = ["AggreVaTe"]


class AggreVaTe(ClonedRollouts, DAgger):
    """DAgger whose data are the expert's costs-to-go instead of its actions.

    Each round runs the DAgger mixture beta_i pi* + (1 - beta_i) pi_hat_i. At visited states
    sampled with probability ``sample_probability`` (about one per trajectory when it is 1/T,
    the paper's "uniformly drawn step"), every action is taken in a copy of the env restored to
    that state and the expert then acts to the episode's end (or ``rollout_horizon`` steps):
    the returns give the cost-to-go Q*(s, a) of each action. The samples and their cost vectors
    are aggregated, and the policy is fitted on all of them with a cost-sensitive loss. This is
    the variant of the paper that explores all actions through state cloning; it has lower
    variance than trying one uniformly drawn action per trajectory.

    Args:
        policy: ``"MlpPolicy"``, ... (Discrete actions).
        env: An env id, a Gymnasium env or a VecEnv (cloneable: ids and plain envs are wrapped
            in :class:`~dagger_gym.wrappers.CloneState`).
        expert: The expert (default: the one shipped for the task).
        sample_probability: Probability that a visited state gets a cost vector.
        rollout_horizon: Expert rollout length after the action (None: to the episode's end).
        tie_break: Cost added to every action but the expert's, far below real cost gaps, so
            that where all actions tie the expert's choice is learned (0 disables it).
        **kwargs: See :class:`~dagger_gym.trainers.dagger.DAgger`.
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        expert: Any = None,
        sample_probability: float = 0.1,
        rollout_horizon: int | None = None,
        tie_break: float = 1e-3,
        **kwargs: Any,
    ) -> None:
        if not 0.0 < sample_probability <= 1.0:
            raise ValueError(f"sample_probability must lie in (0, 1], got {sample_probability}.")
        self.sample_probability = sample_probability
        self.rollout_horizon = rollout_horizon
        self.tie_break = tie_break
        super().__init__(policy, env, expert, **kwargs)

    def _record(self, obs: Any, labels: np.ndarray) -> None:
        assert self.dataset is not None
        mask = self._rng.random(len(labels)) < self.sample_probability
        if not mask.any():
            return
        costs = self._rollout_costs(np.flatnonzero(mask), self._follow_expert)
        self._record_rows(obs, labels, mask, costs)

    @staticmethod
    def _follow_expert(obs: Any, labels: np.ndarray) -> np.ndarray:
        return labels
