"""Registration of the helicopter's ids (called by :func:`dagger_gym.envs.register_envs`)."""

from __future__ import annotations

from dagger_gym.envs.registry import TaskRegistration, register_tasks, task_ids

__all__ = ["IDS", "TASKS", "register"]

TASKS = (
    TaskRegistration(
        env_id="DaggerGym/HelicopterHover-v0",
        entry_point="dagger_gym.envs.helicopter.env:HelicopterEnv",
        max_episode_steps=100,  # tasks.DEFAULT_HORIZON["hover"]
        kwargs={"task": "hover"},
    ),
    TaskRegistration(
        env_id="DaggerGym/HelicopterFunnel-v0",
        entry_point="dagger_gym.envs.helicopter.env:HelicopterEnv",
        max_episode_steps=150,  # tasks.DEFAULT_HORIZON["funnel"]
        kwargs={"task": "funnel"},
    ),
)
"""The hover and funnel ids."""
IDS = task_ids(TASKS)


def register() -> None:
    """Register the hover and funnel ids; calling it twice is harmless."""
    register_tasks(TASKS)
