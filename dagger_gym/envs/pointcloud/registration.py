"""Registration of the point-cloud task's id (called by :func:`dagger_gym.envs.register_envs`)."""

from __future__ import annotations

from dagger_gym.envs.registry import TaskRegistration, register_tasks, task_ids

__all__ = ["IDS", "TASKS", "register"]

TASKS = (
    TaskRegistration(
        env_id="DaggerGym/PointCloud-v0",
        entry_point="dagger_gym.envs.pointcloud.env:PointCloudEnv",
        max_episode_steps=None,  # an episode ends by itself, after n_passes * n_points steps
    ),
)
"""The point-cloud task's id."""
IDS = task_ids(TASKS)


def register() -> None:
    """Register ``DaggerGym/PointCloud-v0``; calling it twice is harmless."""
    register_tasks(TASKS)
