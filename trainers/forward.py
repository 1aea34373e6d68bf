"""Forward training: a non-stationary policy trained one time step at a time (reference §4.1)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dagger_gym.policies import NonStationaryPolicy
from dagger_gym.trainers.base import ImitationAlgorithm, fit_each_round

__all__ = ["ForwardTraining"]


class ForwardTraining(ImitationAlgorithm):
    """Forward training (Ross & Bagnell 2010): policy t learns on the states policies 1..t-1 reach.

    The policies are trained in order, from the first time step to the last.

    Round j runs the trained components for the steps before block j, then lets the expert act
    through block j while recording (state, expert action), then cuts the episode (resets that
    env); the round's data train component j. With ``steps_per_policy=1`` this is the
    reference's algorithm, one policy per time step, which needs T rounds and is impractical
    for long horizons (as §4.1 says); ``steps_per_policy=k`` trains one policy per block of k
    steps, so a horizon of T steps takes T/k rounds. Steps past the last block use the last
    policy. Training ends after the last block, even if ``total_timesteps`` is not used up.

    ``rollout_steps`` counts the *labels* (recorded states) per round; ``total_timesteps``
    counts env steps, roll-ins included. ``predict`` needs the time step: pass the returned
    ``state`` back with ``episode_start`` (as ``evaluate_policy`` does), like a recurrent policy.

    Args:
        policy: The components' policy (``"MlpPolicy"``, ...).
        env: An env id, a Gymnasium env or a VecEnv (with early resets allowed, as SB3's
            ``Monitor`` does by default).
        expert: The expert (default: the one shipped for the task).
        horizon: The episode length T in steps (default: the env's ``max_episode_steps``).
        steps_per_policy: Steps each policy covers (block length).
        warm_start: Initialise policy j from policy j-1's weights.
        **kwargs: See :class:`~dagger_gym.trainers.base.ImitationAlgorithm`; the default learner
            fits each policy on its round's data (``"ogd"`` without decay), and ``return_best``
            defaults to False.
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        expert: Any = None,
        horizon: int | None = None,
        steps_per_policy: int = 1,
        warm_start: bool = True,
        **kwargs: Any,
    ) -> None:
        if steps_per_policy < 1:
            raise ValueError(f"steps_per_policy must be >= 1, got {steps_per_policy}.")
        if horizon is not None and horizon < 1:
            raise ValueError(f"horizon must be a positive number of steps, got {horizon}.")
        self.horizon = horizon
        self.steps_per_policy = int(steps_per_policy)
        self.warm_start = warm_start
        super().__init__(policy, env, expert, **fit_each_round(kwargs))

    def _setup_model(self) -> None:
        if not (
            isinstance(self.policy_class, type)
            and issubclass(self.policy_class, NonStationaryPolicy)
        ):
            horizon = self.horizon or self._episode_limit()
            self.policy_kwargs = {
                "horizon": math.ceil(horizon / self.steps_per_policy),
                "component_class": self.policy_class,
                "component_kwargs": dict(self.policy_kwargs),
                "steps_per_component": self.steps_per_policy,
            }
            self.policy_class = NonStationaryPolicy  # type: ignore[assignment]
        super()._setup_model()

    def _episode_limit(self) -> int:
        spec = self.env.get_attr("spec", [0])[0] if self.env is not None else None
        limit = getattr(spec, "max_episode_steps", None)
        if not limit:
            raise ValueError(
                "ForwardTraining needs the horizon T: pass horizon=... (the env has no "
                "max_episode_steps)."
            )
        return int(limit)

    @property
    def n_policies(self) -> int:
        """The number of policies (blocks of ``steps_per_policy`` steps)."""
        return int(self.policy.horizon)  # type: ignore[attr-defined]

    def _finished(self) -> bool:
        return self._round >= self.n_policies

    # ------------------------------------------------------------------ a round
    @property
    def _block(self) -> int:
        """The block trained this round (0-based)."""
        return self._round - 1

    def _blocks(self) -> np.ndarray:
        return self._episode_steps // self.steps_per_policy

    def _round_progress(self, start: int, steps_taken: int) -> int:
        assert self.dataset is not None
        return len(self.dataset) - start

    def _behaviour_actions(self, obs: Any, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from_expert = self._blocks() >= self._block
        if from_expert.all():
            return labels, from_expert
        actions, _ = self.policy.predict(
            obs, state=(self._episode_steps.copy(),), deterministic=True
        )
        return self._mix(labels, np.asarray(actions), from_expert), from_expert

    def _record(self, obs: Any, labels: np.ndarray) -> None:
        assert self.dataset is not None
        mask = self._blocks() == self._block
        if mask.any():
            self._record_rows(obs, labels, mask)

    def _after_step(self) -> None:
        """Cut the episodes that left the block being trained: nothing after it is needed."""
        assert self.env is not None
        for i in np.flatnonzero(self._blocks() > self._block):
            observation, info = self.env.env_method("reset", indices=[int(i)])[0]
            if isinstance(self._last_obs, dict):
                for key in self._last_obs:
                    self._last_obs[key][i] = observation[key]
            else:
                self._last_obs[i] = observation  # type: ignore[index]
            self._labels[i] = self._labeller.after_env_reset(int(i), observation, info)  # type: ignore[index, union-attr]
            self._episode_ids[i] = self._next_episode
            self._next_episode += 1
            self._episode_steps[i] = 0

    def _update_policy(self, new_indices: np.ndarray) -> dict[str, float]:
        """Fit policy j (this round's block) on this round's data."""
        assert self.dataset is not None and self.learner is not None
        policy: NonStationaryPolicy = self.policy  # type: ignore[assignment]
        block = self._block
        component = policy.component(block)
        if self.warm_start and block > 0:
            component.load_state_dict(policy.component(block - 1).state_dict())
        self._attach_learner(component, policy.optimizer_for(block))
        stats = self.learner.update(self.dataset, new_indices, self._round)
        stats["policy_index"] = block
        return stats
