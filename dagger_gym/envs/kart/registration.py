"""Registration of the kart task's id (called by :func:`dagger_gym.envs.register_envs`)."""

from __future__ import annotations

import gymnasium as gym

__all__ = ["register"]


def register() -> None:
    """Register ``DaggerGym/Kart-v0`` (single and batched); calling it twice is harmless."""
    if "DaggerGym/Kart-v0" not in gym.registry:
        gym.register(
            id="DaggerGym/Kart-v0",
            entry_point="dagger_gym.envs.kart.env:KartEnv",
            vector_entry_point="dagger_gym.envs.kart.vector:KartVectorEnv",
        )
