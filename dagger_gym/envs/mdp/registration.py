"""Registration of the finite-MDP ids (called by :func:`dagger_gym.envs.register_envs`).

The MDPs never end an episode by time themselves (RiverSwim never ends one at all): the
registered ``max_episode_steps`` is their horizon, applied by Gymnasium's ``TimeLimit``.
"""

from __future__ import annotations

from dagger_gym.envs.registry import TaskRegistration, register_tasks, task_ids

__all__ = ["IDS", "TASKS", "register"]

TASKS = (
    TaskRegistration(
        env_id="DaggerGym/RiverSwim-v0",
        entry_point="dagger_gym.envs.mdp.riverswim:RiverSwimEnv",
        max_episode_steps=1000,
    ),
    TaskRegistration(
        env_id="DaggerGym/GridWorld-v0",
        entry_point="dagger_gym.envs.mdp.gridworld:GridWorldEnv",
        max_episode_steps=100,
    ),
)
"""The RiverSwim and GridWorld ids."""
IDS = task_ids(TASKS)


def register() -> None:
    """Register ``DaggerGym/RiverSwim-v0`` and ``DaggerGym/GridWorld-v0``; twice is harmless."""
    register_tasks(TASKS)
