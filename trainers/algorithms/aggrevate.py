"""AggreVaTe: aggregate values to imitate (Ross & Bagnell 2014, beyond the reference)."""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from dagger_gym.learners import cost_regression_losses
from dagger_gym.trainers.algorithms.costs_to_go import ClonedRollouts
from dagger_gym.trainers.algorithms.dagger import DAgger
from dagger_gym.trainers.loop.protocol import Rows

__all__ = ["AggreVaTe"]


class AggreVaTe(ClonedRollouts, DAgger):
    """DAgger whose data are the expert's costs-to-go instead of its actions.

    Each round runs the DAgger mixture beta_i pi* + (1 - beta_i) pi_hat_i. At visited states
    sampled with probability ``sample_probability`` (about one per trajectory when it is 1/T,
    the paper's "uniformly drawn step"), every action is taken in a copy of the env restored to
    that state and the expert then acts to the episode's end (or ``rollout_horizon`` steps):
    the returns give the cost-to-go Q*(s, a) of each action. The samples and their cost vectors
    are aggregated, and the policy is fitted on all of them with a cost-sensitive loss
    (``exploration="clone"``, the default: every action is tried from the cloned state).
    ``exploration="uniform"`` is the paper's cheaper variant: one uniformly drawn action per
    sampled state, whose cost-to-go alone is known (the others are stored as NaN); the policy's
    scores are then regressed on the observed costs
    (:func:`~dagger_gym.learners.cost_regression_losses`, costs divided by ``cost_scale``) and
    it acts greedily on them. Where the expert recovers from any single action (CartPole), the
    uniform variant sees no difference between actions and learns little: clone there.

    Args:
        policy: ``"MlpPolicy"``, ... (Discrete actions).
        env: An env id, a Gymnasium env or a VecEnv (cloneable: ids and plain envs are wrapped
            in :class:`~dagger_gym.wrappers.CloneState`).
        expert: The expert (default: the one shipped for the task).
        sample_probability: Probability that a visited state gets a cost vector.
        rollout_horizon: Expert rollout length after the action (None: to the episode's end).
        tie_break: Cost added to every action but the expert's, far below real cost gaps, so
            that where all actions tie the expert's choice is learned (0 disables it).
        exploration: ``"clone"`` (every action) or ``"uniform"`` (one random action).
        cost_scale: Divides the costs in the uniform variant's regression (default: the
            rollout horizon, else the episode limit, else 1).
        **kwargs: See :class:`~dagger_gym.trainers.algorithms.dagger.DAgger`.
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        expert: Any = None,
        sample_probability: float = 0.1,
        rollout_horizon: int | None = None,
        tie_break: float = 1e-3,
        exploration: str = "clone",
        cost_scale: float | None = None,
        **kwargs: Any,
    ) -> None:
        if not 0.0 < sample_probability <= 1.0:
            raise ValueError(f"sample_probability must lie in (0, 1], got {sample_probability}.")
        if exploration not in ("clone", "uniform"):
            raise ValueError(f"exploration must be 'clone' or 'uniform', got {exploration!r}.")
        self.sample_probability = sample_probability
        self.rollout_horizon = rollout_horizon
        self.tie_break = tie_break
        self.exploration = exploration
        self.cost_scale = cost_scale
        super().__init__(policy, env, expert, **kwargs)

    replica_attributes = ("cost_scale", "exploration", "sample_probability")

    def _loss_fn(self) -> Any:
        if self.exploration == "clone":
            return super()._loss_fn()
        scale = self.cost_scale or self.rollout_horizon
        if scale is None and self.env is not None:
            spec = self.env.get_attr("spec", [0])[0]
            scale = getattr(spec, "max_episode_steps", None)
        return functools.partial(cost_regression_losses, scale=float(scale or 1.0))

    def _rollout_share(self) -> float:
        return self.sample_probability

    def _rollout_copies(self) -> int:
        return 1 if self.exploration == "uniform" else super()._rollout_copies()

    def _record(self, obs: Any, labels: np.ndarray, keep: np.ndarray) -> Rows | None:
        mask = (self._uniform(len(labels)) < self.sample_probability) & keep
        if not mask.any():
            return None
        states = np.flatnonzero(mask)
        if self.exploration == "clone":
            costs = self._rollout_costs(states, self._follow_expert)
        else:
            n_actions = int(self.action_space.n)  # type: ignore[attr-defined]
            explored = self.collector.draws.integers(n_actions, states)  # type: ignore[union-attr]
            observed = self._rollout_costs(states, self._follow_expert, explored)[:, 0]
            costs = np.full((len(states), n_actions), np.nan, dtype=np.float32)
            costs[np.arange(len(states)), explored] = observed
        return self._record_rows(obs, labels, mask, costs)

    @staticmethod
    def _follow_expert(obs: Any, labels: np.ndarray) -> np.ndarray:
        return labels
