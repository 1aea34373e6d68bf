"""The tasks dagger-gym registers with Gymnasium (``DaggerGym/...`` ids).

One sub-package per task family, its files by role: dynamics, task (reward, termination),
expert, render, and a ``registration`` module whose ``register()`` adds its ids through
:func:`dagger_gym.envs.registry.register_tasks`. :data:`FAMILIES` is the explicit list. What
the families share: :mod:`~dagger_gym.envs.cloning` (``get_state``/``set_state``, the
generator's key), :mod:`~dagger_gym.envs.discrete_actions` (one command in [-1, 1] as
``Box`` or ``Discrete(K)``), :mod:`~dagger_gym.envs.arguments` (number arguments checked with
their names), :mod:`~dagger_gym.envs.text` (words in the numpy-drawn frames),
:mod:`~dagger_gym.envs.mujoco_gl` (MuJoCo's OpenGL backend on a machine without a display) and
:mod:`dagger_gym.info_keys` (``info["task_metrics"]``).
``docs/adding-a-task.md`` lists what a new family provides.
"""

from __future__ import annotations

import importlib

__all__ = ["FAMILIES", "register_envs"]

FAMILIES = (
    "fetch",
    "handwriting",
    "helicopter",
    "highway",
    "kart",
    "mdp",
    "platformer",
    "pointcloud",
    "quadrotor",
    "rover",
)
"""The task families, in registration order."""


def register_envs() -> None:
    """Register every dagger-gym task with Gymnasium; calling it twice is harmless."""
    for family in FAMILIES:
        importlib.import_module(f"dagger_gym.envs.{family}.registration").register()


register_envs()
