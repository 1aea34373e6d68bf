"""The one way a task family registers its ids with Gymnasium.

Each family's ``registration`` module lists its ids as :class:`TaskRegistration` records and
hands them to :func:`register_tasks`; it imports nothing of the family itself, so that the ids
of a family whose optional extra (MuJoCo, highway-env) is missing are still registered and
``gymnasium.make`` says what to install, where a missing id would fail with Gymnasium's
"doesn't exist", which reads like a typo.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

__all__ = ["TaskRegistration", "register_tasks", "task_ids"]


@dataclass(frozen=True, kw_only=True)
class TaskRegistration:
    """One id and what ``gymnasium.register`` gets for it.

    Attributes:
        env_id: ``"DaggerGym/<Name>-v<N>"``; bump N when the dynamics or the reward change.
        entry_point: ``"dagger_gym.envs.<family>.<module>:<Class>"``, imported by
            ``gymnasium.make`` only.
        max_episode_steps: The horizon: the step at which the env truncates its episodes with
            its default arguments, or, for an env that never ends an episode itself, the time
            limit Gymnasium's ``TimeLimit`` adds. ``None`` only for a task without one (its
            episodes end by themselves, such as a word's last letter). Required, so that every
            registration says which.
        kwargs: Constructor arguments fixed by the id (``{"task": "hover"}``).
        vector_entry_point: ``"module:Class"`` of a batched version for
            ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``, if any; it
            receives ``max_episode_steps`` as an argument.
    """

    env_id: str
    entry_point: str
    max_episode_steps: int | None
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    vector_entry_point: str | None = None


def register_tasks(tasks: Iterable[TaskRegistration]) -> None:
    """Register each task with Gymnasium, skipping ids already registered (so twice is harmless).

    Args:
        tasks: A family's registrations.
    """
    for task in tasks:
        if task.env_id in gym.registry:
            continue
        gym.register(
            id=task.env_id,
            entry_point=task.entry_point,
            max_episode_steps=task.max_episode_steps,
            kwargs=dict(task.kwargs),
            vector_entry_point=task.vector_entry_point,
        )


def task_ids(tasks: Iterable[TaskRegistration]) -> tuple[str, ...]:
    """The ids of ``tasks``, in order (a registration module's ``IDS``)."""
    return tuple(task.env_id for task in tasks)
