"""Registration of ``DaggerGym/Highway-v0`` (called by :func:`dagger_gym.envs.register_envs`).

highway-env is an optional extra. The id is registered whether or not it is installed, and
nothing here imports it: without it, ``gymnasium.make("DaggerGym/Highway-v0")`` raises an
``ImportError`` that names ``pip install "dagger-gym[highway]"``. Leaving the id out would make
the same call fail with Gymnasium's "Environment DaggerGym/Highway doesn't exist", which reads
like a typo and does not say what to install.
"""

from __future__ import annotations

from dagger_gym.envs.registry import TaskRegistration, register_tasks, task_ids

__all__ = ["IDS", "TASKS", "register"]

TASKS = (
    TaskRegistration(
        env_id="DaggerGym/Highway-v0",
        entry_point="dagger_gym.envs.highway.env:HighwayEnv",
        max_episode_steps=30,  # HighwayEnv's default duration of 30 s, one decision a second
    ),
)
"""The highway id."""
IDS = task_ids(TASKS)


def register() -> None:
    """Register ``DaggerGym/Highway-v0``; calling it twice is harmless."""
    register_tasks(TASKS)
