"""The experts the library ships, looked up by task: :func:`expert_for`, :func:`shipped_experts`.

One explicit table, :data:`SHIPPED_EXPERTS`, maps each Gymnasium id with a shipped observation
expert to its factory and a one-line description; it is built when this module is imported,
whatever was imported before (no registration by side effect). The tasks of dagger-gym itself
(``DaggerGym/...`` ids) carry their own privileged expert, ``env.unwrapped.expert_action()``,
reached through :class:`~dagger_gym.experts.EnvExpert` (``expert="env"``); they are listed from
Gymnasium's registry, where :func:`dagger_gym.envs.register_envs` puts them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import gymnasium as gym

from dagger_gym.envs import register_envs
from dagger_gym.experts.base import EnvExpert, Expert
from dagger_gym.experts.classic_control import (
    AcrobotExpert,
    CartPoleExpert,
    MountainCarContinuousExpert,
    MountainCarExpert,
    PendulumExpert,
)
from dagger_gym.naming import did_you_mean

__all__ = [
    "SHIPPED_EXPERTS",
    "ShippedExpert",
    "expert_for",
    "register_expert",
    "shipped_expert_ids",
    "shipped_experts",
]

ENV_EXPERT_DESCRIPTION = "EnvExpert: the env's own privileged expert_action()"
"""How :func:`shipped_experts` describes the expert of a ``DaggerGym/...`` task."""


class ShippedExpert(NamedTuple):
    """One row of :data:`SHIPPED_EXPERTS`."""

    factory: Callable[[], Expert]
    """Builds a fresh expert for the task."""
    description: str
    """One line for ``dagger-gym list``."""


SHIPPED_EXPERTS: dict[str, ShippedExpert] = {
    "CartPole-v1": ShippedExpert(
        CartPoleExpert, "CartPoleExpert: linear state feedback, push right iff K.x > 0"
    ),
    "Pendulum-v1": ShippedExpert(
        PendulumExpert, "PendulumExpert: energy swing-up blended into LQR balance"
    ),
    "MountainCar-v0": ShippedExpert(
        MountainCarExpert, "MountainCarExpert: switching line in the phase plane"
    ),
    "MountainCarContinuous-v0": ShippedExpert(
        MountainCarContinuousExpert,
        "MountainCarContinuousExpert: constant throttle along the velocity",
    ),
    "Acrobot-v1": ShippedExpert(
        AcrobotExpert, "AcrobotExpert: energy pumping on the actuated joint, with a ceiling"
    ),
}
"""Gymnasium id -> the observation expert dagger-gym ships for it (classic control)."""

_USER_EXPERTS: dict[str, Callable[[], Expert]] = {}


def register_expert(env_id: str, factory: Callable[[], Expert]) -> None:
    """Make :func:`expert_for` return ``factory()`` for ``env_id`` (a user's own expert).

    A registration takes precedence over the shipped expert of the same id. It lives in this
    process only: a ``SubprocVecEnv`` worker started with ``spawn`` does not see it, so pass
    the expert itself (``expert=...``) to trainers that label in workers.

    Args:
        env_id: A Gymnasium id such as ``"CartPole-v1"``.
        factory: Builds a fresh expert for that task.
    """
    if not callable(factory):
        raise TypeError(f"register_expert needs a callable that builds an Expert, got {factory!r}.")
    _USER_EXPERTS[env_id] = factory


def shipped_experts() -> dict[str, str]:
    """Every task dagger-gym ships an expert for: env id -> a one-line description.

    Holds the classic-control observation experts and the ``DaggerGym/...`` tasks (whose expert
    is their own ``expert_action()``), sorted by id; experts added with :func:`register_expert`
    are not shipped and are not listed.
    """
    register_envs()
    table = {env_id: row.description for env_id, row in SHIPPED_EXPERTS.items()}
    table.update({env_id: ENV_EXPERT_DESCRIPTION for env_id in _dagger_gym_ids()})
    return dict(sorted(table.items()))


def shipped_expert_ids() -> list[str]:
    """The ids with an observation expert (shipped or registered); prefer :func:`shipped_experts`.

    The ``DaggerGym/...`` tasks, whose expert is the env's own, are not included.
    """
    return sorted(set(SHIPPED_EXPERTS) | set(_USER_EXPERTS))


def _dagger_gym_ids() -> list[str]:
    return sorted(env_id for env_id in gym.registry if env_id.startswith("DaggerGym/"))


def _factory(env_id: str | None) -> Callable[[], Expert] | None:
    if env_id is None:
        return None
    if env_id in _USER_EXPERTS:
        return _USER_EXPERTS[env_id]
    shipped = SHIPPED_EXPERTS.get(env_id)
    return shipped.factory if shipped is not None else None


def _strip_module(env_id: str) -> str:
    # "dagger_gym:DaggerGym/Handwriting-v0" -> "DaggerGym/Handwriting-v0"
    return env_id.split(":", 1)[1] if ":" in env_id else env_id


def expert_for(env_or_id: gym.Env[Any, Any] | str, **make_kwargs: Any) -> Expert:
    """The expert the library ships for a task.

    Envs of dagger-gym provide their own privileged expert (``expert_action()`` on the unwrapped
    env), which is returned as an :class:`EnvExpert`; Gymnasium's classic-control tasks have
    observation experts in :mod:`dagger_gym.experts.classic_control` (:data:`SHIPPED_EXPERTS`).

    Args:
        env_or_id: An env (its ``spec.id`` decides) or a registered id.
        **make_kwargs: Arguments for ``gymnasium.make`` when an id of an env that provides its
            own expert is given (the env is built to read its action space).

    Returns:
        A fresh expert for the task.

    Raises:
        ValueError: If the library ships no expert for the task, naming the closest ids.
    """
    if isinstance(env_or_id, str):
        factory = _factory(_strip_module(env_or_id))
        if factory is not None:
            return factory()
        try:
            env = gym.make(env_or_id, **make_kwargs)
        except gym.error.Error as error:
            raise ValueError(_unknown_message(_strip_module(env_or_id), str(error))) from error
        try:
            return expert_for(env)
        finally:
            env.close()
    env = env_or_id
    env_id = env.spec.id if env.spec is not None else None
    factory = _factory(env_id)
    if factory is not None:
        return factory()
    if hasattr(env.unwrapped, "expert_action"):
        return EnvExpert(env.action_space)
    raise ValueError(_unknown_message(env_id or type(env.unwrapped).__name__, ""))


def _unknown_message(env_id: str, detail: str) -> str:
    candidates = sorted(set(shipped_experts()) | set(_USER_EXPERTS))
    hint = did_you_mean(env_id, candidates, n=3, cutoff=0.5)
    known = ", ".join(candidates)
    extra = f" ({detail})" if detail else ""
    return (
        f"dagger-gym ships no expert for {env_id!r}{extra}.{hint} Tasks with a shipped expert: "
        f"{known}. For another task pass your own expert (an SB3 model, a callable on a batch of "
        "observations, or a dagger_gym.experts.Expert)."
    )
