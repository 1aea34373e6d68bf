"""Registration of the platformer's ids (called by :func:`dagger_gym.envs.register_envs`)."""

from __future__ import annotations

import gymnasium as gym

__all__ = ["register"]


def register() -> None:
    """Register ``DaggerGym/Platformer-v0``; calling it twice is harmless."""
    if "DaggerGym/Platformer-v0" not in gym.registry:
        gym.register(
            id="DaggerGym/Platformer-v0",
            entry_point="dagger_gym.envs.platformer:PlatformerEnv",
        )
