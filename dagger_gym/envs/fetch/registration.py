"""Registration of the Fetch ids (called by :func:`dagger_gym.envs.register_envs`).

MuJoCo and gymnasium-robotics are an optional extra. As for ``DaggerGym/Highway-v0``, the ids are
registered whether or not they are installed, and nothing here imports them: without them,
``gymnasium.make("DaggerGym/FetchReach-v0")`` raises an ``ImportError`` that names
``pip install "dagger-gym[mujoco]"``, where a missing id would fail with Gymnasium's "Environment
DaggerGym/FetchReach doesn't exist", which reads like a typo and does not say what to install.
"""

from __future__ import annotations

from dagger_gym.envs.registry import TaskRegistration, register_tasks, task_ids

__all__ = ["IDS", "MAX_EPISODE_STEPS", "TASKS", "register"]

MAX_EPISODE_STEPS = 50
"""gymnasium-robotics' ``max_episode_steps`` of the Fetch tasks (and the envs' ``max_steps``)."""

TASKS = tuple(
    TaskRegistration(
        env_id=f"DaggerGym/{name}-v0",
        entry_point=f"dagger_gym.envs.fetch.env:{name}Env",
        max_episode_steps=MAX_EPISODE_STEPS,
    )
    for name in ("FetchReach", "FetchPush", "FetchPickAndPlace")
)
"""The three Fetch ids; each entry point is the class of :mod:`dagger_gym.envs.fetch.env`."""
IDS = task_ids(TASKS)


def register() -> None:
    """Register the three Fetch ids; calling it twice is harmless."""
    register_tasks(TASKS)
