"""SEARN: search-based structured prediction as a sequence of cost-sensitive classifications.

Reference §3.4 (Daumé III, Langford & Marcu 2009).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from dagger_gym.policies import MixturePolicy
from dagger_gym.trainers.algorithms.costs_to_go import ClonedRollouts
from dagger_gym.trainers.algorithms.mixture import MixtureTrainer
from dagger_gym.trainers.loop.protocol import Rows

__all__ = ["SEARN"]

_COST_ESTIMATES = ("rollout", "expert")
_ROLLOUT_COST = 4.0
"""Simulated steps per collected step that the default ``rollout_fraction`` aims at."""


class SEARN(ClonedRollouts, MixtureTrainer):
    """SEARN: h_n = (1 - alpha) h_(n-1) + alpha h'_n, h'_n a cost-sensitive classifier.

    h_0 is the expert. Round n runs h_(n-1); at the visited states it estimates the cost-to-go
    of every action by taking the action and then following h_(n-1) to the episode's end, in
    copies of the env restored from the visited state (``cost_estimate="rollout"``; the cost is
    the task's loss: ``info["cost"]`` where the env reports one, minus the reward otherwise).
    h'_n is trained on those examples alone with a cost-sensitive loss
    (:func:`~dagger_gym.learners.cost_sensitive_losses`). ``cost_estimate="expert"`` is the
    cheap variant the literature uses when rollouts are too dear: cost 0 for the expert's
    action, 1 for the others. ``predict`` is the returned policy: the mixture without h_0.

    Args:
        policy: The components' policy (``"MlpPolicy"``, ``LinearPolicy``, ...).
        env: An env id, a Gymnasium env or a VecEnv (envs must support state cloning for
            rollouts: ids and plain envs are wrapped in :class:`~dagger_gym.wrappers.CloneState`).
        expert: The expert (default: the one shipped for the task).
        alpha: The mixing rate (the reference compares 1, 0.8, 0.4 and 0.1).
        cost_estimate: ``"rollout"`` or ``"expert"``.
        rollout_fraction: The share of visited states at which costs are estimated by rollouts
            (the others are not used: SEARN needs a cost vector per example). None (default):
            chosen so that a round simulates about 4 steps per step it collects, i.e.
            ``4 / (n_actions * (rollout_horizon + 1))`` (CartPole: 0.095), keeping a round
            within a few times the cost of a DAgger round; ``learn`` prints the expected
            number of simulated steps (``verbose=1``) and warns when it exceeds 10 per step.
        rollout_horizon: Rollout length after the first action (default 20: a truncated
            cost-to-go, which sees the consequences of an action within 20 steps; None: to the
            episode's end, exact but costing a whole episode per action and visited state).
        tie_break: Cost added to every action but the expert's, far below real cost gaps, so
            that where all actions tie the expert's choice is learned (0 disables it).
        **kwargs: See :class:`~dagger_gym.trainers.algorithms.mixture.MixtureTrainer`.

    Raises:
        TypeError: For an action space that is not ``Discrete``.
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        expert: Any = None,
        alpha: float = 0.1,
        cost_estimate: str = "rollout",
        rollout_fraction: float | None = None,
        rollout_horizon: int | None = 20,
        tie_break: float = 1e-3,
        **kwargs: Any,
    ) -> None:
        if cost_estimate not in _COST_ESTIMATES:
            raise ValueError(
                f"cost_estimate must be one of {_COST_ESTIMATES}, got {cost_estimate!r}."
            )
        if rollout_fraction is not None and not 0.0 < rollout_fraction <= 1.0:
            raise ValueError(
                f"rollout_fraction must lie in (0, 1] or be None, got {rollout_fraction}."
            )
        self.cost_estimate = cost_estimate
        self.rollout_fraction = rollout_fraction
        self.rollout_horizon = rollout_horizon
        self.tie_break = tie_break
        super().__init__(policy, env, expert, alpha=alpha, **kwargs)
        if self.rollout_fraction is None and kwargs.get("_init_setup_model", True):
            length = self._rollout_length()
            n_actions = self._rollout_copies()
            self.rollout_fraction = min(1.0, _ROLLOUT_COST / (n_actions * length))

    replica_attributes = ("cost_estimate", "rollout_fraction")

    def _rollout_share(self) -> float:
        return 0.0 if self.cost_estimate == "expert" else float(self.rollout_fraction or 0.0)

    # ------------------------------------------------------------------ costs
    def _record(self, obs: Any, labels: np.ndarray, keep: np.ndarray) -> Rows | None:
        n_actions = int(self.action_space.n)  # type: ignore[attr-defined]
        if self.cost_estimate == "expert":
            mask = keep
            costs = 1.0 - np.eye(n_actions, dtype=np.float32)[labels[mask]]
        else:
            mask = (self._uniform(len(labels)) < self.rollout_fraction) & keep
            if not mask.any():
                return None
            costs = self._rollout_costs(np.flatnonzero(mask), self._continuation)
        return self._record_rows(obs, labels, mask, costs)

    def _continuation(self, obs: Any, labels: np.ndarray) -> np.ndarray:
        """h_(n-1), the mixture with the expert, acting in the rollout copies."""
        return self._behaviour_actions(obs, labels)[0]

    # ------------------------------------------------------------------ the mixture update
    def _mix_in(self, component: torch.nn.Module) -> None:
        mixture: MixturePolicy = self.policy  # type: ignore[assignment]
        mixture.mix_in(component, self.alpha, copy_policy=False)  # type: ignore[arg-type]
