"""Env state cloning: snapshot an env, restore it later, replay the same future.

SEARN estimates the cost-to-go of every action at a visited state by rolling out the current
policy from that state once per action (reference §3.4), and AggreVaTe rolls out the expert
after one exploratory action; both need to put an env back into a state it was in before. The
protocol is two methods, :class:`SupportsStateCloning`: ``get_state()`` returns an opaque
snapshot, ``set_state(state)`` restores it, and restoring a snapshot and replaying the same
actions gives exactly the same observations, rewards, ``terminated`` and ``truncated`` flags as
the first time (the env's random generator and the time limit included).

dagger-gym's own envs implement the protocol on the unwrapped env; each snapshot is a dict that
holds the env's random generator (its bit generator's state, :func:`generator_state`) under
:data:`GENERATOR_KEY`, restored with :func:`restore_generator_state`. :func:`get_env_state` and
:func:`set_env_state` make any env built by ``gymnasium.make`` cloneable:

- if a layer of the wrapper chain implements the protocol, its snapshot is used;
- otherwise the unwrapped env is copied generically: a deep copy of its ``__dict__`` without
  the spaces, the spec and the rendering objects (pygame screens, clocks, windows), plus the
  state of its ``np_random`` bit generator. This is exact for envs whose whole state lives in
  Python attributes, such as Gymnasium's classic-control tasks; an env that keeps state
  elsewhere (a physics engine in C, another process) must implement the protocol itself.

In both cases the step counter of every ``TimeLimit`` and the reset flag of ``OrderEnforcing``
in the chain are saved and restored too, so a truncation happens at the same step on replay.
Other wrappers' internal counters (episode statistics, frame stacks) are not saved.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

__all__ = [
    "GENERATOR_KEY",
    "EnvSnapshot",
    "SupportsStateCloning",
    "check_cloneable",
    "generator_state",
    "get_env_state",
    "restore_generator_state",
    "set_env_state",
]

GENERATOR_KEY = "generator"
"""The key of a dagger-gym env's ``get_state()`` dict that holds its random generator's state.

Snapshots live in memory (the trainers' rollouts, :class:`~dagger_gym.wrappers.CloneState`, Ray
workers of one run); none is written to disk, so no older key is read.
"""


@runtime_checkable
class SupportsStateCloning(Protocol):
    """An env (or wrapper) that can snapshot and restore its full state."""

    def get_state(self) -> Any:
        """An opaque snapshot of the state, unaffected by later steps."""
        ...

    def set_state(self, state: Any) -> None:
        """Restore a snapshot returned by :meth:`get_state`; it may be restored many times."""
        ...


# The wrapper attributes that decide the future of an episode, by wrapper class.
_WRAPPER_COUNTERS: dict[type[gym.Wrapper[Any, Any, Any, Any]], tuple[str, ...]] = {
    gym.wrappers.TimeLimit: ("_elapsed_steps",),
    gym.wrappers.OrderEnforcing: ("_has_reset",),
}

# Attributes of the unwrapped env that are configuration or rendering, never copied.
_SKIPPED_ATTRIBUTES = frozenset(
    {
        "_np_random",  # restored through its bit generator's state
        "action_space",
        "observation_space",
        "spec",
        "metadata",
        "render_mode",
        "screen",
        "clock",
        "surf",
        "window",
        "viewer",
        "isopen",
    }
)
_RENDER_HINTS = ("render", "screen", "window", "viewer", "surf", "clock", "display", "font")
_RENDER_MODULES = ("pygame", "pyglet", "matplotlib")


@dataclass(frozen=True)
class EnvSnapshot:
    """A snapshot of an env's wrapper chain, opaque to users; picklable for ``SubprocVecEnv``.

    Attributes:
        layers: The class names of the chain, outermost first, to check a restore target.
        source: The index in ``layers`` of the layer whose ``get_state`` made ``payload``, or
            ``None`` for a generic copy of the unwrapped env.
        payload: That layer's state, or the deep-copied ``__dict__`` of the unwrapped env.
        rng_state: For a generic copy: the bit generator's class name and state, or ``None``
            if the env had no generator yet.
        wrapper_counters: ``(layer index, {attribute: value})`` for each TimeLimit and
            OrderEnforcing in the chain.
    """

    layers: tuple[str, ...]
    source: int | None
    payload: Any
    rng_state: tuple[str, dict[str, Any]] | None
    wrapper_counters: tuple[tuple[int, dict[str, Any]], ...]


def _chain(env: Any, caller: str) -> list[gym.Env[Any, Any]]:
    """The layers of ``env``, outermost first, without layers that only delegate cloning."""
    if not isinstance(env, gym.Env):
        hint = (
            " For a VecEnv, wrap each env in dagger_gym.wrappers.CloneState and call "
            "vec_env.env_method('get_state') / env_method('set_state', state, indices=[i])."
            if hasattr(env, "env_method")
            else ""
        )
        raise TypeError(f"{caller} takes one gymnasium.Env, got {type(env).__name__}.{hint}")
    layers: list[gym.Env[Any, Any]] = []
    layer: gym.Env[Any, Any] = env
    while True:
        if not getattr(layer, "_delegates_state_cloning", False):
            layers.append(layer)
        if not isinstance(layer, gym.Wrapper):
            return layers
        layer = layer.env


def _cloning_layer(layers: list[gym.Env[Any, Any]]) -> int | None:
    for index, layer in enumerate(layers):
        if isinstance(layer, SupportsStateCloning):
            return index
    return None


def _is_render_related(name: str, value: Any) -> bool:
    module = type(value).__module__ or ""
    return module.split(".")[0] in _RENDER_MODULES or any(h in name.lower() for h in _RENDER_HINTS)


def _copy_attributes(unwrapped: gym.Env[Any, Any]) -> dict[str, Any]:
    """A deep copy of the unwrapped env's attributes that make up its state."""
    memo: dict[int, Any] = {}
    copied: dict[str, Any] = {}
    for name, value in vars(unwrapped).items():
        if name in _SKIPPED_ATTRIBUTES:
            continue
        if (type(value).__module__ or "").split(".")[0] in _RENDER_MODULES:
            continue
        try:
            copied[name] = copy.deepcopy(value, memo)
        except Exception as error:
            if _is_render_related(name, value):
                continue
            raise TypeError(
                f"Cannot clone the state of {type(unwrapped).__name__}: its attribute {name!r} "
                f"({type(value).__name__}) cannot be deep-copied ({error}). Implement "
                "get_state() -> snapshot and set_state(snapshot) on the env (the "
                "dagger_gym.envs.cloning.SupportsStateCloning protocol)."
            ) from error
    return copied


def _rng_state(unwrapped: gym.Env[Any, Any]) -> tuple[str, dict[str, Any]] | None:
    generator = vars(unwrapped).get("_np_random")
    if generator is None:
        return None
    bit_generator = generator.bit_generator
    return type(bit_generator).__name__, copy.deepcopy(bit_generator.state)


def _restore_rng(
    unwrapped: gym.Env[Any, Any], rng_state: tuple[str, dict[str, Any]] | None
) -> None:
    if rng_state is None:
        vars(unwrapped).pop("_np_random", None)  # back to gymnasium's "not seeded yet"
        return
    name, state = rng_state
    generator = vars(unwrapped).get("_np_random")
    if generator is None or type(generator.bit_generator).__name__ != name:
        generator = np.random.Generator(getattr(np.random, name)())
        unwrapped.np_random = generator
    # In place, so that anything holding the env's generator sees the restored stream.
    generator.bit_generator.state = copy.deepcopy(state)


def generator_state(generator: np.random.Generator) -> dict[str, Any]:
    """A copy of ``generator``'s bit generator state, for a ``get_state()`` dict.

    Args:
        generator: The env's random generator (``np_random``).

    Returns:
        The state, independent of later draws; :func:`restore_generator_state` puts it back.
    """
    return copy.deepcopy(dict(generator.bit_generator.state))


def restore_generator_state(generator: np.random.Generator, state: Any) -> None:
    """Put a saved ``bit_generator.state`` back into ``generator`` (in place), for ``set_state``.

    Raises:
        ValueError: If the state is not one of this generator's kind, saying how to restore.
    """
    try:
        generator.bit_generator.state = copy.deepcopy(state)
    except (TypeError, ValueError, KeyError) as error:
        raise ValueError(
            f"The state's random generator does not fit this env's ({error}); restore states "
            "only into an env built the same way."
        ) from error


def get_env_state(env: gym.Env[Any, Any]) -> EnvSnapshot:
    """Snapshot the full state of ``env`` and its wrapper chain.

    Args:
        env: An env, for instance the one ``gymnasium.make`` returns (with its wrappers).

    Returns:
        A snapshot for :func:`set_env_state`, independent of later steps.

    Raises:
        TypeError: If ``env`` is not a ``gymnasium.Env``, or if no layer implements
            :class:`SupportsStateCloning` and the unwrapped env cannot be deep-copied.
    """
    layers = _chain(env, "get_env_state")
    counters = tuple(
        (index, {name: copy.deepcopy(getattr(layer, name)) for name in names})
        for index, layer in enumerate(layers)
        for kind, names in _WRAPPER_COUNTERS.items()
        if isinstance(layer, kind)
    )
    names = tuple(type(layer).__name__ for layer in layers)
    source = _cloning_layer(layers)
    if source is not None:
        payload = layers[source].get_state()  # type: ignore[attr-defined]
        return EnvSnapshot(names, source, payload, None, counters)
    unwrapped = layers[-1]
    return EnvSnapshot(names, None, _copy_attributes(unwrapped), _rng_state(unwrapped), counters)


def set_env_state(env: gym.Env[Any, Any], state: EnvSnapshot) -> None:
    """Restore a snapshot taken by :func:`get_env_state` on this env (or one built the same way).

    The snapshot is copied again on restore, so it can be restored any number of times.

    Args:
        env: The env to restore, with the same wrapper chain as the one snapshotted.
        state: The snapshot.

    Raises:
        TypeError: If ``state`` is not a snapshot from :func:`get_env_state`.
        ValueError: If ``env``'s wrapper chain differs from the snapshotted one.
    """
    if not isinstance(state, EnvSnapshot):
        raise TypeError(
            f"set_env_state needs a snapshot from get_env_state, got {type(state).__name__}; "
            "pass what get_env_state(env) (or CloneState.get_state()) returned."
        )
    layers = _chain(env, "set_env_state")
    names = tuple(type(layer).__name__ for layer in layers)
    if names != state.layers:
        raise ValueError(
            f"The snapshot was taken from an env with layers {' -> '.join(state.layers)}, but "
            f"this env has {' -> '.join(names)}; restore it into the env it came from or one "
            "built the same way (same id and wrappers)."
        )
    if state.source is not None:
        layers[state.source].set_state(state.payload)  # type: ignore[attr-defined]
    else:
        unwrapped = layers[-1]
        attributes = vars(unwrapped)
        for name in [n for n in attributes if n not in state.payload]:
            if name not in _SKIPPED_ATTRIBUTES and not _is_render_related(name, attributes[name]):
                del attributes[name]  # created after the snapshot
        _restore_rng(unwrapped, state.rng_state)  # first: the np_random setter resets the seed
        attributes.update(copy.deepcopy(state.payload))
    for index, values in state.wrapper_counters:
        for name, value in values.items():
            setattr(layers[index], name, copy.deepcopy(value))


def check_cloneable(env: gym.Env[Any, Any]) -> None:
    """Raise a ``TypeError`` now, not in the middle of a rollout, if ``env`` cannot be cloned.

    An env is cloneable when a layer of its chain implements :class:`SupportsStateCloning`, or
    when its unwrapped env can be deep-copied (see the module docstring).

    Args:
        env: The env to check.

    Raises:
        TypeError: If :func:`get_env_state` would fail, with the fix in the message.
    """
    layers = _chain(env, "check_cloneable")
    if _cloning_layer(layers) is None:
        _copy_attributes(layers[-1])
