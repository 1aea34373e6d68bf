"""Registration of ``DaggerGym/Highway-v0`` (called by :func:`dagger_gym.envs.register_envs`).

highway-env is an optional extra. The id is registered whether or not it is installed, and
nothing here imports it: without it, ``gymnasium.make("DaggerGym/Highway-v0")`` raises an
``ImportError`` that names ``pip install "dagger-gym[highway]"``. Leaving the id out would make
the same call fail with Gymnasium's "Environment DaggerGym/Highway doesn't exist", which reads
like a typo and does not say what to install.
"""

from __future__ import annotations

import gymnasium as gym

__all__ = ["register"]


def register() -> None:
    """Register ``DaggerGym/Highway-v0``; calling it twice is harmless."""
    if "DaggerGym/Highway-v0" not in gym.registry:
        gym.register(
            id="DaggerGym/Highway-v0",
            entry_point="dagger_gym.envs.highway.env:HighwayEnv",
        )
