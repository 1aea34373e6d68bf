"""Registration of the handwriting task's id (called by :func:`dagger_gym.envs.register_envs`)."""

from __future__ import annotations

from dagger_gym.envs.registry import TaskRegistration, register_tasks, task_ids

__all__ = ["IDS", "TASKS", "register"]

TASKS = (
    TaskRegistration(
        env_id="DaggerGym/Handwriting-v0",
        entry_point="dagger_gym.envs.handwriting.env:HandwritingEnv",
        max_episode_steps=None,  # an episode is a word: it ends at the word's last letter
    ),
)
"""The handwriting task's id."""
IDS = task_ids(TASKS)


def register() -> None:
    """Register ``DaggerGym/Handwriting-v0``; calling it twice is harmless."""
    register_tasks(TASKS)
