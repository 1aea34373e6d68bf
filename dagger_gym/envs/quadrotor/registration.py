"""Registration of the quadrotor's ids (called by :func:`dagger_gym.envs.register_envs`).

MuJoCo is an optional extra. The ids are registered whether or not it is installed, and nothing
here imports it: without it, ``gymnasium.make("DaggerGym/QuadrotorForest-v0")`` raises an
``ImportError`` that names ``pip install "dagger-gym[mujoco]"`` (raised by
:mod:`~dagger_gym.envs.quadrotor.sim`), as the highway family does for highway-env. Leaving the
ids out would make the same call fail with Gymnasium's "doesn't exist", which reads like a typo.
"""

from __future__ import annotations

from dagger_gym.envs.registry import TaskRegistration, register_tasks, task_ids

__all__ = ["IDS", "TASKS", "register"]

TASKS = (
    TaskRegistration(
        env_id="DaggerGym/QuadrotorHover-v0",
        entry_point="dagger_gym.envs.quadrotor.hover:QuadrotorHoverEnv",
        max_episode_steps=250,  # hover's default max_steps
        kwargs={"task": "hover"},
    ),
    TaskRegistration(
        env_id="DaggerGym/QuadrotorWaypoints-v0",
        entry_point="dagger_gym.envs.quadrotor.hover:QuadrotorHoverEnv",
        max_episode_steps=750,  # waypoints' default max_steps
        kwargs={"task": "waypoints"},
    ),
    TaskRegistration(
        env_id="DaggerGym/QuadrotorTracking-v0",
        entry_point="dagger_gym.envs.quadrotor.tracking:QuadrotorTrackingEnv",
        max_episode_steps=450,  # 4 waypoints of 2 s and 1 s of hold, at 50 Hz
    ),
    TaskRegistration(
        env_id="DaggerGym/QuadrotorForest-v0",
        entry_point="dagger_gym.envs.quadrotor.forest:QuadrotorForestEnv",
        max_episode_steps=2000,  # twice the time to the goal of the default 30 m forest
    ),
)
"""The hover, waypoints, tracking and forest ids."""
IDS = task_ids(TASKS)


def register() -> None:
    """Register the hover, waypoints, tracking and forest ids; calling it twice is harmless."""
    register_tasks(TASKS)
