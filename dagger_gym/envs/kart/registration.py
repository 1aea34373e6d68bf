"""Registration of the kart task's id (called by :func:`dagger_gym.envs.register_envs`)."""

from __future__ import annotations

from dagger_gym.envs.registry import TaskRegistration, register_tasks, task_ids

__all__ = ["IDS", "TASKS", "register"]

TASKS = (
    TaskRegistration(
        env_id="DaggerGym/Kart-v0",
        entry_point="dagger_gym.envs.kart.env:KartEnv",
        max_episode_steps=2000,  # KartEnv's default max_steps
        vector_entry_point="dagger_gym.envs.kart.vector:KartVectorEnv",
    ),
)
"""The kart's id, single and batched."""
IDS = task_ids(TASKS)


def register() -> None:
    """Register ``DaggerGym/Kart-v0`` (single and batched); calling it twice is harmless."""
    register_tasks(TASKS)
