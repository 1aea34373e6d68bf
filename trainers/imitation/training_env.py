"""Preparing the training env and its expert: the one place the expert is normalised.

The trainers' constructors, :meth:`~dagger_gym.trainers.ImitationAlgorithm.load`,
:meth:`~dagger_gym.trainers.ImitationAlgorithm.resume` and ``set_env`` all go through
:func:`prepare_training_env`, so that an env given as an id, a Gymnasium env or a VecEnv is
wrapped the same way (docs/architecture.md: labels computed inside the env's process by
:class:`~dagger_gym.wrappers.QueryExpert`, plus state cloning for the rollout trainers).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from stable_baselines3.common.env_util import is_wrapped, make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from dagger_gym.experts import Expert, as_expert, check_action_space, expert_for
from dagger_gym.trainers.collectors.env_copies import EnvWrapper
from dagger_gym.wrappers import QueryExpert

__all__ = ["check_observation_space", "prepare_training_env", "resolve_expert"]
"""A trainer's ``wrap_training_env``: wraps one env with the expert that labels it."""


def resolve_expert(
    expert: Any, env: str | gym.Env[Any, Any] | VecEnv, env_kwargs: dict[str, Any] | None = None
) -> Expert:
    """The expert as an :class:`~dagger_gym.experts.Expert`, checked against ``env``'s actions.

    Args:
        expert: An Expert, an SB3 model or policy, a callable on a batch of observations,
            ``"env"``, or None for the expert dagger-gym ships for the task.
        env: An env id, a Gymnasium env or a VecEnv (its spec names the task).
        env_kwargs: Arguments of an env given by id (an env's own expert may depend on them).

    Returns:
        The expert.

    Raises:
        ValueError: If no expert is given and none is shipped for the task.
    """
    if isinstance(env, str):
        made = gym.make(env, **(env_kwargs or {}))
        check_observation_space(made.observation_space, env)
        if expert is None:
            resolved = expert_for(env, **(env_kwargs or {}))
            check_action_space(resolved, made.action_space)
            return resolved
        action_space = made.action_space
        if expert == "env":
            _check_env_expert(made, env)
        source: Any = env
    elif isinstance(env, VecEnv):
        check_observation_space(env.observation_space, type(env).__name__)
        action_space = env.action_space
        source = env.get_attr("spec", [0])[0]
        if source is None and expert is None:
            raise ValueError(
                "The training VecEnv has no spec to look up a shipped expert: pass expert=... "
                "(an SB3 model, a callable, a dagger_gym Expert, or 'env')."
            )
        source = getattr(source, "id", source)
        if expert == "env":
            _check_env_expert(env, source)
    else:
        check_observation_space(env.observation_space, getattr(env.spec, "id", None) or env)
        action_space = env.action_space
        source = env
        if expert == "env":
            _check_env_expert(env, getattr(env.spec, "id", None))
    resolved = expert_for(source) if expert is None else as_expert(expert, action_space)
    check_action_space(resolved, action_space, where="training env")
    return resolved


_OBSERVATION_SPACES = (
    gym.spaces.Box,
    gym.spaces.Discrete,
    gym.spaces.MultiDiscrete,
    gym.spaces.MultiBinary,
)


def check_observation_space(space: gym.Space[Any], env: Any) -> None:
    """Observations SB3's policies take: Box, Discrete, MultiDiscrete, MultiBinary, a Dict of them.

    Raises:
        TypeError: For another space (Text, Graph, Sequence, Tuple, ...), before SB3 fails on
            it with an unrelated message.
    """
    parts = space.spaces.values() if isinstance(space, gym.spaces.Dict) else [space]
    for part in parts:
        if not isinstance(part, _OBSERVATION_SPACES):
            name = env if isinstance(env, str) else type(getattr(env, "unwrapped", env)).__name__
            raise TypeError(
                f"{name} has {type(part).__name__} observations, which SB3's policies "
                "cannot take: they take Box, Discrete, MultiDiscrete, MultiBinary, or a Dict of "
                "these. Encode the observations with a gymnasium.ObservationWrapper (e.g. text "
                "as a Box of character codes) and pass the wrapped env."
            )


def _check_env_expert(env: gym.Env[Any, Any] | VecEnv, name: Any) -> None:
    """``expert="env"`` needs an env with its own ``expert_action()``: refuse at construction.

    Raises:
        ValueError: Naming the env and the experts to use instead.
    """
    if isinstance(env, VecEnv):
        try:
            env.get_attr("expert_action", [0])
            return
        except AttributeError:
            unwrapped = env.get_attr("unwrapped", [0])[0]
    else:
        unwrapped = env.unwrapped
        if callable(getattr(unwrapped, "expert_action", None)):
            return
    task = name if name is not None else type(unwrapped).__name__
    raise ValueError(
        f"expert='env' asks the env for its own expert_action(), and {task}'s env "
        f"({type(unwrapped).__name__}) has none. Leave expert= out to use the expert "
        "dagger-gym ships for the task (dagger_gym.experts.expert_for), or pass an SB3 model, "
        "a callable on a batch of observations, or a dagger_gym Expert."
    )


def prepare_training_env(
    env: str | gym.Env[Any, Any] | VecEnv | None,
    expert: Any,
    wrap: EnvWrapper,
    n_envs: int = 1,
    env_kwargs: dict[str, Any] | None = None,
) -> tuple[VecEnv | None, Expert | None]:
    """Build or wrap the training env so that it labels itself; resolve the expert.

    Args:
        env: An id (``n_envs`` copies are made), a Gymnasium env (wrapped in ``Monitor`` and
            ``wrap``, in a ``DummyVecEnv``), a VecEnv (kept: its envs are labelled by the
            trainer unless they are wrapped in QueryExpert), or None.
        expert: See :func:`resolve_expert`.
        wrap: The trainer's ``wrap_training_env``.
        n_envs: Copies of an env given by id.
        env_kwargs: Arguments of an env given by id (``gymnasium.make``'s keywords).

    Returns:
        The VecEnv (None for None) and the expert (None if it is to be resolved later, for a
        VecEnv or no env with no expert given).
    """
    if env is None:
        return None, None if expert is None else as_expert(expert, None)
    if isinstance(env, str):
        resolved = resolve_expert(expert, env, env_kwargs)
        venv = make_vec_env(
            env,
            n_envs=n_envs,
            env_kwargs=env_kwargs,
            wrapper_class=wrap,
            wrapper_kwargs={"expert": resolved},
        )
        return venv, resolved
    if isinstance(env, VecEnv):
        return env, None if expert is None else resolve_expert(expert, env)
    if not isinstance(env, gym.Env):
        raise TypeError(
            f"env must be an env id, a gymnasium.Env or an SB3 VecEnv, got {type(env).__name__}."
        )
    resolved = resolve_expert(expert, env)
    if is_wrapped(env, QueryExpert):
        return DummyVecEnv([lambda: env if is_wrapped(env, Monitor) else Monitor(env)]), resolved
    monitored = env if is_wrapped(env, Monitor) else Monitor(env)
    return DummyVecEnv([lambda: wrap(monitored, resolved)]), resolved
