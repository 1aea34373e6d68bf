"""The tasks dagger-gym registers with Gymnasium (``DaggerGym/...`` ids)."""

from __future__ import annotations

import gymnasium as gym

__all__ = ["register_envs"]


def register_envs() -> None:
    """Register every dagger-gym task with Gymnasium; calling it twice is harmless."""
    if "DaggerGym/Handwriting-v0" not in gym.registry:
        gym.register(
            id="DaggerGym/Handwriting-v0",
            entry_point="dagger_gym.envs.handwriting:HandwritingEnv",
        )


register_envs()
