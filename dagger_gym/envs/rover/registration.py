"""Registration of the rover's id (called by :func:`dagger_gym.envs.register_envs`)."""

from __future__ import annotations

from dagger_gym.envs.registry import TaskRegistration, register_tasks, task_ids

__all__ = ["IDS", "TASKS", "register"]

TASKS = (
    TaskRegistration(
        env_id="DaggerGym/Rover-v0",
        entry_point="dagger_gym.envs.rover.env:RoverEnv",
        max_episode_steps=None,  # the env truncates at its own horizon
    ),
)
"""The rover's id."""
IDS = task_ids(TASKS)


def register() -> None:
    """Register ``DaggerGym/Rover-v0``; calling it twice is harmless."""
    register_tasks(TASKS)
