"""More envs like the training VecEnv's: for Ray workers and for cost-to-go rollouts.

A copy is ``gymnasium.make`` of the training env's spec in ``Monitor`` and the trainer's
wrappers, so that a training env's snapshot restores into it and a worker's envs are the
driver's.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecEnv

from dagger_gym.experts import Expert

__all__ = ["EnvWrapper", "copy_factory"]

EnvWrapper = Callable[[gym.Env[Any, Any], Expert], gym.Env[Any, Any]]
"""A trainer's ``wrap_training_env``: (env, expert) -> the env as the trainer needs it."""


def copy_factory(
    venv: VecEnv, wrap: EnvWrapper, expert: Expert, purpose: str
) -> Callable[[], gym.Env[Any, Any]]:
    """A function that builds one more env like the training VecEnv's, from its spec.

    The copy is ``gymnasium.make`` of the spec (same id, arguments and step limit), in
    ``Monitor`` and the trainer's wrappers, so that a training env's snapshot restores into it
    (rollouts) and a Ray worker's envs are the driver's (:mod:`dagger_gym.trainers.collectors.ray`).

    Args:
        venv: The training VecEnv.
        wrap: The trainer's ``wrap_training_env``.
        expert: The expert that labels the copy.
        purpose: What the copies are for, for the error message.

    Raises:
        ValueError: If the training env has no spec (it was not built by ``gymnasium.make``).
    """
    spec = venv.get_attr("spec", [0])[0]
    if spec is None:
        raise ValueError(
            f"{purpose}: copies of the training env are built from its spec, and it has none: "
            "build the env with gymnasium.make (or pass its id)."
        )

    def make_env() -> gym.Env[Any, Any]:
        base = gym.make(spec.id, max_episode_steps=spec.max_episode_steps, **spec.kwargs)
        return wrap(Monitor(base), expert)

    return make_env
