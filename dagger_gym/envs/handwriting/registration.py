"""Registration of the handwriting task's ids (called by :func:`dagger_gym.envs.register_envs`)."""

from __future__ import annotations

import gymnasium as gym

__all__ = ["register"]


def register() -> None:
    """Register ``DaggerGym/Handwriting-v0``; calling it twice is harmless."""
    if "DaggerGym/Handwriting-v0" not in gym.registry:
        gym.register(
            id="DaggerGym/Handwriting-v0",
            entry_point="dagger_gym.envs.handwriting:HandwritingEnv",
        )
