"""``QueryExpert``: label every observation the env returns with the expert's action."""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym

from dagger_gym.experts import Expert, as_expert, check_action_space

__all__ = ["EXPERT_ACTION_KEY", "QueryExpert"]

EXPERT_ACTION_KEY = "expert_action"
"""The ``info`` key under which :class:`QueryExpert` puts the expert's label."""


class QueryExpert(gym.Wrapper[Any, Any, Any, Any]):
    """Put the expert's action for the observation being returned into ``info``.

    At ``reset`` and at every ``step``, ``info["expert_action"]`` is pi*(s) for the state whose
    observation is returned (reference Algorithm 4.1: D_i = {(s, pi*(s))}). The expert runs in
    the env's own process, so under ``SubprocVecEnv`` labels are computed in parallel in the
    workers, and privileged experts (planners reading the simulator) see the true state.

    With SB3's automatic resets, the label of a new episode's first observation arrives in
    ``VecEnv.reset_infos``; the step's own ``info`` then labels the terminal observation.

    Args:
        env: The env to label.
        expert: An :class:`~dagger_gym.experts.Expert`, an SB3 model, a callable on a batch of
            observations, or ``"env"`` for the env's own ``expert_action()``.

    Attributes:
        expert_queries: How many labels this wrapper has computed.
    """

    def __init__(self, env: gym.Env[Any, Any], expert: Expert | Any = "env") -> None:
        super().__init__(env)
        self.expert = as_expert(expert, env.action_space)
        check_action_space(self.expert, env.action_space)
        self.expert_queries = 0

    def _label(self, observation: Any, info: dict[str, Any]) -> dict[str, Any]:
        info = dict(info)
        info[EXPERT_ACTION_KEY] = self.expert.label(observation, self.env)
        self.expert_queries += 1
        return info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset and label the first observation."""
        observation, info = self.env.reset(seed=seed, options=options)
        return observation, self._label(observation, info)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step and label the returned observation."""
        observation, reward, terminated, truncated, info = self.env.step(action)
        return observation, reward, terminated, truncated, self._label(observation, info)
