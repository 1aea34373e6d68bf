"""Registration of the platformer's id (called by :func:`dagger_gym.envs.register_envs`)."""

from __future__ import annotations

from dagger_gym.envs.registry import TaskRegistration, register_tasks, task_ids

__all__ = ["IDS", "TASKS", "register"]

TASKS = (
    TaskRegistration(
        env_id="DaggerGym/Platformer-v0",
        entry_point="dagger_gym.envs.platformer.env:PlatformerEnv",
        max_episode_steps=300,  # PlatformerEnv's default max_steps
    ),
)
"""The platformer's id."""
IDS = task_ids(TASKS)


def register() -> None:
    """Register ``DaggerGym/Platformer-v0``; calling it twice is harmless."""
    register_tasks(TASKS)
