"""The ``CloneState`` wrapper: ``get_state()`` / ``set_state(state)`` on any cloneable env."""

from __future__ import annotations

from typing import Any, TypeVar

import gymnasium as gym

from dagger_gym.envs.cloning import EnvSnapshot, check_cloneable, get_env_state, set_env_state

__all__ = ["CloneState"]

ObsType = TypeVar("ObsType")
ActType = TypeVar("ActType")


class CloneState(gym.Wrapper[ObsType, ActType, ObsType, ActType]):
    """Expose ``get_state()`` and ``set_state(state)`` on an env and its whole wrapper chain.

    SEARN estimates the cost-to-go of each action at a visited state by a rollout of the current
    policy from that state (reference §3.4), and AggreVaTe takes one exploratory action and then
    follows the expert to the end of the episode; both have to return to the visited state, once
    per rollout. This wrapper gives the env that ability through the functions
    :func:`~dagger_gym.envs.cloning.get_env_state` and
    :func:`~dagger_gym.envs.cloning.set_env_state` of :mod:`dagger_gym.envs.cloning`:

    - if a layer of the wrapped chain implements ``get_state``/``set_state`` (dagger-gym's envs
      do), its snapshot is used;
    - otherwise the unwrapped env is deep-copied (its ``__dict__`` without spaces, spec and
      rendering objects) together with the state of its ``np_random`` generator, which is
      exact for Gymnasium's classic-control tasks;
    - and in both cases the step counter of every ``TimeLimit`` and the reset flag of
      ``OrderEnforcing`` are saved, so that a replay truncates at the same step.

    Restoring a snapshot and replaying the same actions then gives the same observations,
    rewards, ``terminated`` and ``truncated`` flags. A snapshot can be restored many times. The
    methods are reachable through Stable-Baselines3 VecEnvs, which look methods up with
    ``get_wrapper_attr``: ``states = vec_env.env_method("get_state")`` and
    ``vec_env.env_method("set_state", states[i], indices=[i])``. Snapshots are picklable, so
    this works across ``SubprocVecEnv`` workers too. The VecEnv's own buffers are not part of the
    snapshot: keep the observation the env had when it was cloned.

    Example:
        >>> env = CloneState(gym.make("CartPole-v1"))
        >>> observation, _ = env.reset(seed=0)
        >>> snapshot = env.get_state()
        >>> first = env.step(0)[0]
        >>> env.set_state(snapshot)
        >>> bool((env.step(0)[0] == first).all())
        True

    Args:
        env: The env to make cloneable.

    Raises:
        TypeError: If the env can be neither snapshotted through the protocol nor deep-copied.
    """

    # get_env_state skips this layer: it only forwards to the chain below.
    _delegates_state_cloning = True

    def __init__(self, env: gym.Env[ObsType, ActType]) -> None:
        super().__init__(env)
        check_cloneable(env)

    def get_state(self) -> EnvSnapshot:
        """A snapshot of the wrapped env's full state, unaffected by later steps.

        Returns:
            An opaque, picklable snapshot for :meth:`set_state`.
        """
        return get_env_state(self.env)

    def set_state(self, state: Any) -> None:
        """Restore a snapshot returned by :meth:`get_state` of this env (or one built alike).

        Args:
            state: The snapshot.
        """
        set_env_state(self.env, state)
