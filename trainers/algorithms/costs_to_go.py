"""Cost-to-go estimates by rollouts from cloned states (SEARN §3.4; AggreVaTe).

At a visited state s, the cost-to-go of action a under a continuation policy pi is
Q_pi(s, a) = c(s, a) + E[sum of later costs following pi]. It is estimated by restoring s in one
copy of the env per action, taking a in each, and then letting pi act in all copies at once (one
batched prediction per step) until every copy's episode ends or ``horizon`` steps have passed.
A step's cost is ``info["cost"]`` when the env reports one, and minus its reward otherwise.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

from dagger_gym.data import AggregatedDataset
from dagger_gym.experts import Expert
from dagger_gym.learners import cost_sensitive_losses
from dagger_gym.trainers.collectors.env_copies import copy_factory
from dagger_gym.wrappers import CloneState, QueryExpert, expert_action_from

__all__ = ["ClonedRollouts", "Continuation", "CostToGo"]

Continuation = Callable[[Any, np.ndarray], np.ndarray]
"""Maps (observations, expert labels) of the rollout copies to their next actions."""


class CostToGo:
    """Estimate Q(s, a) for actions of a ``Discrete`` space by parallel rollouts.

    Args:
        make_env: Builds one env like a training env (same wrappers, so that a snapshot of a
            training env restores into it, and with :class:`~dagger_gym.wrappers.QueryExpert`
            so that continuations can follow the expert).
        n_copies: Env copies, one per first action scored at once (the number of actions to
            score every action, 1 for a single explored action).
        horizon: Rollout length after the first action (``None``: to the episode's end).
    """

    def __init__(
        self, make_env: Callable[[], gym.Env[Any, Any]], n_copies: int, horizon: int | None = None
    ) -> None:
        if horizon is not None and horizon < 1:
            raise ValueError(f"rollout_horizon must be a positive integer or None, got {horizon}.")
        self.envs = DummyVecEnv([make_env for _ in range(n_copies)])
        self.envs.reset()  # the checkers and OrderEnforcing want a reset before any step
        self.n_copies = n_copies
        self.horizon = horizon
        self.simulated_steps = 0
        """Env steps spent on rollouts so far (all copies)."""

    def estimate(
        self, state: Any, continuation: Continuation, first_actions: np.ndarray | None = None
    ) -> np.ndarray:
        """Costs-to-go of ``first_actions`` (default: every action) at the snapshotted ``state``.

        Args:
            state: A snapshot from ``get_state()`` of a training env.
            continuation: The policy that acts after the first action.
            first_actions: One first action per env copy.

        Returns:
            ``(n_copies,)`` float32 costs, one per first action.
        """
        for index in range(self.n_copies):
            self.envs.env_method("set_state", state, indices=[index])
        actions = np.arange(self.n_copies) if first_actions is None else np.asarray(first_actions)
        costs = np.zeros(self.n_copies, dtype=np.float64)
        alive = np.ones(self.n_copies, dtype=bool)
        steps = 0
        while True:
            obs, rewards, dones, infos = self.envs.step(actions)
            self.simulated_steps += int(alive.sum())
            step_costs = np.array(
                [info.get("cost", -reward) for info, reward in zip(infos, rewards, strict=True)]
            )
            costs += np.where(alive, step_costs, 0.0)
            alive &= ~dones
            steps += 1
            if not alive.any() or (self.horizon is not None and steps > self.horizon):
                return costs.astype(np.float32)
            labels = np.stack(
                [
                    np.asarray(expert_action_from(info, f"rollout env {i}"))
                    for i, info in enumerate(infos)
                ]
            )
            actions = continuation(obs, labels)

    def check_replay(self, steps: int = 5) -> None:
        """Check once that restored copies replay alike, as the rollouts assume.

        The first copy's state is restored into every copy and the same actions are taken in
        all of them, twice. Copies that disagree, or a second pass
        that differs from the first, mean ``get_state``/``set_state`` miss part of the state
        (kept in a module global, a shared simulator, an unseeded generator): every cost-to-go
        would be wrong without a sign, so this refuses.

        Raises:
            ValueError: Naming the env, the step and the fix.
        """
        state = self.envs.env_method("get_state", indices=[0])[0]
        n_actions = int(getattr(self.envs.action_space, "n", 1))
        passes: list[list[np.ndarray]] = []
        for _ in range(2):
            for index in range(self.n_copies):
                self.envs.env_method("set_state", state, indices=[index])
            trace = []
            for step in range(steps):
                actions = np.full(self.n_copies, step % n_actions)
                obs, rewards, dones, _ = self.envs.step(actions)
                trace.append(np.concatenate([_flat(obs), rewards[:, None]], axis=1))
                if dones.any():
                    break
            passes.append(trace)
        first, second = passes
        for step, (a, b) in enumerate(zip(first, second, strict=False)):
            if not (np.allclose(a, a[:1], equal_nan=True) and np.allclose(a, b, equal_nan=True)):
                name = type(self.envs.envs[0].unwrapped).__name__
                raise ValueError(
                    f"{name} does not replay from a restored state: copies set to the same "
                    f"state and given the same actions diverged at step {step + 1}, so every "
                    "cost-to-go from rollouts would be wrong. Part of its state lives outside "
                    "what get_state()/set_state() restore (a module global, a simulator shared "
                    "by the copies, a generator other than the env's np_random): keep the whole "
                    "state on the env instance, or give its unwrapped env exact "
                    "get_state()/set_state() methods."
                )
        if len(first) != len(second):
            raise ValueError("the two replays of the restored state ended at different steps.")

    def close(self) -> None:
        """Close the rollout envs."""
        self.envs.close()


class ClonedRollouts:
    """Mixin of the trainers that learn from costs-to-go (SEARN, AggreVaTe).

    Their training envs are wrapped in :class:`~dagger_gym.wrappers.CloneState`, their dataset
    holds one cost per action, their learner minimises a cost-sensitive loss, and
    :meth:`_rollout_costs` estimates the costs with :class:`CostToGo` in copies of the task.
    The trainer sets ``rollout_horizon`` and ``tie_break`` (a cost added to every action but
    the expert's, so that ties go the expert's way) and provides the ``ImitationAlgorithm``
    attributes.
    """

    rollout_horizon: int | None
    tie_break: float
    _cost_to_go: CostToGo | None = None
    _rollout_stream: np.random.Generator | None = None

    replica_attributes = ("rollout_horizon", "tie_break")

    def _check_discrete(self) -> None:
        space = self.action_space  # type: ignore[attr-defined]
        if not isinstance(space, gym.spaces.Discrete):
            raise TypeError(
                f"{type(self).__name__} needs a Discrete action space (it scores every action), "
                f"got {space}. Use DAgger or SMILe for continuous actions, or discretise the "
                "actions with a wrapper."
            )

    @classmethod
    def wrap_training_env(cls, env: gym.Env[Any, Any], expert: Expert) -> gym.Env[Any, Any]:
        """Label with the expert and make the env cloneable (for the rollouts)."""
        return CloneState(QueryExpert(env, expert, defer_errors=True))

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_cost_to_go"]  # type: ignore[misc]

    def _make_dataset(self) -> AggregatedDataset:
        self._check_discrete()
        space = self.action_space  # type: ignore[attr-defined]
        return AggregatedDataset(self.observation_space, space, n_costs=int(space.n))  # type: ignore[attr-defined]

    def _loss_fn(self) -> Any:
        return cost_sensitive_losses

    def _rollout_costs(
        self,
        env_indices: np.ndarray,
        continuation: Continuation,
        first_actions: np.ndarray | None = None,
    ) -> np.ndarray:
        """Costs-to-go at the current states of the envs ``env_indices``.

        With ``first_actions`` (one per state), of that action only; otherwise of every action.
        """
        states = self.env.env_method("get_state", indices=[int(i) for i in env_indices])  # type: ignore[attr-defined]
        estimator = self._rollouts()
        actions = [None] * len(states) if first_actions is None else [[a] for a in first_actions]
        rows = []
        for index, state, first in zip(env_indices, states, actions, strict=True):
            # The continuation draws from the stream of the env whose state is rolled out.
            self._rollout_stream = self.collector.draws.stream(int(index))  # type: ignore[attr-defined]
            try:
                rows.append(estimator.estimate(state, continuation, first))
            finally:
                self._rollout_stream = None
        costs = np.stack(rows)
        if first_actions is not None:
            return costs
        if self.tie_break:
            # Where actions tie (a strong expert recovers from any one action), the expert's
            # own choice is as good as any: prefer it, by a margin far below any real gap.
            labels = self.collector.labels[env_indices]  # type: ignore[attr-defined]
            costs += self.tie_break * (np.arange(costs.shape[1]) != labels[:, None])
        return costs

    def _rollout_copies(self) -> int:
        """Env copies per estimate: one per action (every action is scored)."""
        return int(self.action_space.n)  # type: ignore[attr-defined]

    def _rollout_share(self) -> float:
        """The share of visited states whose costs are estimated by rollouts."""
        raise NotImplementedError

    def _rollout_length(self) -> int:
        """Steps of one rollout at most: the horizon plus the first action, or an episode."""
        if self.rollout_horizon is not None:
            return self.rollout_horizon + 1
        spec = self.env.get_attr("spec", [0])[0] if self.env is not None else None  # type: ignore[attr-defined]
        return int(getattr(spec, "max_episode_steps", None) or 1000)

    def _before_learn(self, total_timesteps: int) -> None:
        """Check that clones replay, and say how many steps the rollouts will simulate."""
        super()._before_learn(total_timesteps)  # type: ignore[misc]
        share = self._rollout_share()
        if share <= 0.0:
            return
        self._rollouts()  # built once, and its replay checked before anything is collected
        budget = total_timesteps - self.num_timesteps  # type: ignore[attr-defined]
        per_step = share * self._rollout_copies() * self._rollout_length()
        message = (
            f"{type(self).__name__}: about {int(budget * per_step):,} simulated steps for "
            f"{budget:,} collected steps ({per_step:.1f} per step: {share:g} of the visited "
            f"states x {self._rollout_copies()} actions x up to {self._rollout_length()} steps)"
        )
        if self.verbose >= 1:  # type: ignore[attr-defined]
            print(message + ".")
        if per_step > 10.0:
            warnings.warn(
                message + ". Lower the share of states with rollouts or the rollout_horizon "
                "to make it cheaper.",
                stacklevel=3,
            )

    def _rollouts(self) -> CostToGo:
        if self._cost_to_go is None:
            expert = self._resolve_expert()  # type: ignore[attr-defined]
            make_env = copy_factory(self.env, self.wrap_training_env, expert, "Rollouts")  # type: ignore[attr-defined]
            self._cost_to_go = CostToGo(make_env, self._rollout_copies(), self.rollout_horizon)
            self._cost_to_go.check_replay()
        return self._cost_to_go


def _flat(obs: Any) -> np.ndarray:
    """A VecEnv's observations as one (n_envs, d) float array (Dict observations joined)."""
    parts = [obs[key] for key in sorted(obs)] if isinstance(obs, dict) else [obs]
    return np.concatenate(
        [np.asarray(part, dtype=np.float64).reshape(len(part), -1) for part in parts], axis=1
    )
