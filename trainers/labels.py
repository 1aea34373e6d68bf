"""Pairing every observation the trainer acts on with the expert's label (DESIGN §3).

Labels come from :class:`~dagger_gym.wrappers.QueryExpert` inside the envs when every env of the
VecEnv is wrapped (computed in the workers, in parallel under ``SubprocVecEnv``); the label of a
new episode's first observation is then in the base VecEnv's ``reset_infos``. Otherwise they are
computed here: observation experts on the batch, privileged experts through
``VecEnv.env_method("expert_action")`` (the env's state is the returned observation's, the
automatic reset included).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from dagger_gym.experts import Expert
from dagger_gym.wrappers import EXPERT_ACTION_KEY, QueryExpert

__all__ = ["ExpertLabeller"]


def _stack(labels: list[Any]) -> np.ndarray:
    return np.stack([np.asarray(label) for label in labels])


class ExpertLabeller:
    """The expert's labels for the observations a VecEnv returns.

    Args:
        env: The training VecEnv.
        expert: The expert (checked against the env's action space by the trainer).
    """

    def __init__(self, env: VecEnv, expert: Expert) -> None:
        self.env = env
        self.expert = expert
        self.in_env = all(env.env_is_wrapped(QueryExpert))
        """Whether the envs label themselves (QueryExpert) or this object labels."""

    def after_reset(self, obs: Any) -> np.ndarray:
        """Labels of the observations ``VecEnv.reset()`` returned."""
        if self.in_env:
            return _stack([info[EXPERT_ACTION_KEY] for info in self._reset_infos()])
        return self.label(obs, np.arange(self.env.num_envs))

    def after_step(self, obs: Any, infos: list[dict[str, Any]], dones: np.ndarray) -> np.ndarray:
        """Labels of the observations ``VecEnv.step()`` returned, across automatic resets."""
        if not self.in_env:
            return self.label(obs, np.arange(self.env.num_envs))
        reset_infos = self._reset_infos() if np.any(dones) else []
        return _stack(
            [
                reset_infos[i][EXPERT_ACTION_KEY] if dones[i] else info[EXPERT_ACTION_KEY]
                for i, info in enumerate(infos)
            ]
        )

    def after_env_reset(self, index: int, obs: Any, info: dict[str, Any]) -> Any:
        """The label of one env reset by hand (``env_method("reset")``) with its returned obs."""
        if self.in_env:
            return info[EXPERT_ACTION_KEY]
        batch = {k: v[None] for k, v in obs.items()} if isinstance(obs, dict) else obs[None]
        return self.label(batch, np.array([index]))[0]

    def label(self, obs: Any, indices: np.ndarray) -> np.ndarray:
        """Label here: observation experts on the batch, privileged ones via the envs."""
        if self.expert.privileged:
            actions = self.env.env_method("expert_action", indices=[int(i) for i in indices])
            return _stack([self.expert.check_label(action) for action in actions])
        return self.expert.label_batch(obs)

    def _reset_infos(self) -> list[dict[str, Any]]:
        """The infos of the last automatic resets, from the innermost VecEnv.

        VecEnv wrappers (``VecTransposeImage``, ``VecNormalize``) keep a ``reset_infos`` of their
        own that their ``step`` does not fill; the base VecEnv's is the real one.
        """
        venv = self.env
        while isinstance(venv, VecEnvWrapper):
            venv = venv.venv
        return venv.reset_infos
