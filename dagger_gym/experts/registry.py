"""The experts the library ships, looked up by task: :func:`expert_for`."""

from __future__ import annotations

import difflib
from collections.abc import Callable
from typing import Any

import gymnasium as gym

from dagger_gym.experts.base import EnvExpert, Expert

__all__ = ["expert_for", "register_expert", "shipped_expert_ids"]

_FACTORIES: dict[str, Callable[[], Expert]] = {}


def register_expert(env_id: str, factory: Callable[[], Expert]) -> None:
    """Register the expert the library ships for ``env_id``.

    Args:
        env_id: A Gymnasium id such as ``"CartPole-v1"``.
        factory: Builds a fresh expert for that task.
    """
    _FACTORIES[env_id] = factory


def shipped_expert_ids() -> list[str]:
    """The env ids that have a shipped observation expert (env-provided experts aside)."""
    return sorted(_FACTORIES)


def _strip_module(env_id: str) -> str:
    # "dagger_gym:DaggerGym/Handwriting-v0" -> "DaggerGym/Handwriting-v0"
    return env_id.split(":", 1)[1] if ":" in env_id else env_id


def expert_for(env_or_id: gym.Env[Any, Any] | str, **make_kwargs: Any) -> Expert:
    """The expert the library ships for a task.

    Envs of dagger-gym provide their own privileged expert (``expert_action()`` on the unwrapped
    env), which is returned as an :class:`EnvExpert`; Gymnasium's classic-control tasks have
    observation experts in :mod:`dagger_gym.experts.classic_control`.

    Args:
        env_or_id: An env (its ``spec.id`` decides) or a registered id.
        **make_kwargs: Arguments for ``gymnasium.make`` when an id of an env that provides its
            own expert is given (the env is built to read its action space).

    Returns:
        A fresh expert for the task.

    Raises:
        ValueError: If the library ships no expert for the task, naming the closest ids.
    """
    import dagger_gym.experts.classic_control  # noqa: F401  (registers the shipped experts)

    if isinstance(env_or_id, str):
        env_id = _strip_module(env_or_id)
        if env_id in _FACTORIES:
            return _FACTORIES[env_id]()
        try:
            env = gym.make(env_or_id, **make_kwargs)
        except gym.error.Error as error:
            raise ValueError(_unknown_message(env_id, str(error))) from error
        try:
            return expert_for(env)
        finally:
            env.close()
    env = env_or_id
    env_id = env.spec.id if env.spec is not None else None
    if env_id is not None and env_id in _FACTORIES:
        return _FACTORIES[env_id]()
    if hasattr(env.unwrapped, "expert_action"):
        return EnvExpert(env.action_space)
    raise ValueError(_unknown_message(env_id or type(env.unwrapped).__name__, ""))


def _unknown_message(env_id: str, detail: str) -> str:
    import dagger_gym.envs  # noqa: F401  (registers the dagger-gym ids)

    candidates = sorted(set(_FACTORIES) | {i for i in gym.registry if i.startswith("DaggerGym/")})
    close = difflib.get_close_matches(env_id, candidates, n=3, cutoff=0.5)
    hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    known = ", ".join(candidates)
    extra = f" ({detail})" if detail else ""
    return (
        f"dagger-gym ships no expert for {env_id!r}{extra}.{hint} Tasks with a shipped expert: "
        f"{known}. For another task pass your own expert (an SB3 model, a callable on a batch of "
        "observations, or a dagger_gym.experts.Expert)."
    )
