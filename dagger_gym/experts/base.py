"""The expert interface: who labels the states the learner visits.

The reduction of imitation learning to online learning (reference §3.3, §4.1) needs an expert
pi* that can be *queried* at any state the learner reaches, not only demonstrations. An expert
here is an object with an ``action_space`` and a ``label`` method. Two kinds exist:

- observation experts compute the action from the observation alone (a state-feedback law, an
  SB3 model, any callable on a batch of observations); they can label in any process;
- privileged experts read the simulator's true state (a planner, the true letter of a word);
  they label inside the env's own process, through :class:`dagger_gym.wrappers.QueryExpert`
  or ``VecEnv.env_method("expert_action")``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = [
    "CallableExpert",
    "EnvExpert",
    "Expert",
    "ExpertError",
    "SB3Expert",
    "as_expert",
    "check_action_space",
]


class ExpertError(ValueError):
    """An expert that does not fit the env it labels (wrong space, actions outside the space)."""


def _describe(space: gym.Space[Any]) -> str:
    return repr(space)


def spaces_match(expert_space: gym.Space[Any], env_space: gym.Space[Any]) -> bool:
    """Whether an expert's action space can label an env with ``env_space``.

    Spaces match when they are equal, or (for ``Box``) when they have the same shape and bounds
    up to dtype, since an expert written with float64 arithmetic labels a float32 env fine.
    """
    if expert_space == env_space:
        return True
    if isinstance(expert_space, gym.spaces.Box) and isinstance(env_space, gym.spaces.Box):
        return (
            expert_space.shape == env_space.shape
            and np.allclose(expert_space.low, env_space.low)
            and np.allclose(expert_space.high, env_space.high)
        )
    return False


def check_action_space(expert: Expert, env_space: gym.Space[Any], where: str = "env") -> None:
    """Raise :class:`ExpertError` unless ``expert`` labels actions of ``env_space``.

    Args:
        expert: The expert to check.
        env_space: The action space of the env it will label.
        where: A name for the env in the message.

    Raises:
        ExpertError: If the spaces differ, with both spaces in the message.
    """
    if not spaces_match(expert.action_space, env_space):
        raise ExpertError(
            f"The expert's action space {_describe(expert.action_space)} does not match the "
            f"{where}'s action space {_describe(env_space)}. Give an expert written for this "
            "task (dagger_gym.experts.expert_for(env_id) returns the shipped one), or wrap the "
            "env so that its action space is the expert's."
        )


class Expert:
    """An expert policy pi* that labels the states the learner visits.

    Subclasses implement :meth:`_label_batch` (observation experts) or override :meth:`label`
    (privileged experts). The first labels an expert returns are checked against its action
    space, so that an expert returning out-of-range actions fails at once with a clear message
    rather than silently poisoning the aggregated dataset.

    Attributes:
        action_space: The space the expert's actions lie in.
        privileged: True when the expert needs the env itself (its true state), so that it can
            only label inside the env's process.
    """

    privileged: bool = False

    def __init__(self, action_space: gym.Space[Any]) -> None:
        """Create the expert.

        Args:
            action_space: The space its actions lie in; checked against every env it labels.
        """
        if not isinstance(action_space, gym.Space):
            raise TypeError(
                f"An expert needs a gymnasium.spaces.Space as action_space, got {action_space!r}."
            )
        self.action_space = action_space
        self._checked = False

    def label(self, observation: Any, env: gym.Env[Any, Any] | None = None) -> Any:
        """The expert's action for one observation (and, for privileged experts, the env).

        Args:
            observation: One observation, as the env returned it.
            env: The env the observation comes from; privileged experts read its true state.

        Returns:
            One action of ``action_space``.
        """
        batch = _add_batch_dim(observation)
        return self.label_batch(batch)[0]

    def label_batch(self, observations: Any) -> np.ndarray:
        """The expert's actions for a batch of observations (leading axis: the batch).

        Args:
            observations: An array (or a dict of arrays, for Dict spaces) with a batch axis.

        Returns:
            An array of actions, one row per observation.
        """
        actions = np.asarray(self._label_batch(observations))
        actions = self._cast(actions)
        if not self._checked:
            self._check_actions(actions)
        return actions

    def _label_batch(self, observations: Any) -> np.ndarray:
        raise NotImplementedError(
            f"{type(self).__name__} is a privileged expert: it labels through label(obs, env)."
        )

    def _cast(self, actions: np.ndarray) -> np.ndarray:
        space = self.action_space
        if isinstance(space, gym.spaces.Discrete):
            if actions.ndim > 1:
                actions = actions.reshape(actions.shape[0])
            if np.issubdtype(actions.dtype, np.floating):
                rounded = np.rint(actions)
                if not np.allclose(rounded, actions):
                    raise ExpertError(
                        f"The expert returned non-integer actions {actions[:5]} for the discrete "
                        f"space {space}; return integers 0..{space.n - 1}."
                    )
                actions = rounded
            return actions.astype(np.int64)
        if isinstance(space, gym.spaces.Box):
            return actions.astype(space.dtype, copy=False).reshape((-1, *space.shape))
        if isinstance(space, gym.spaces.MultiDiscrete | gym.spaces.MultiBinary):
            return np.rint(actions).astype(np.int64).reshape((-1, *space.shape))
        return actions

    def _check_actions(self, actions: np.ndarray) -> None:
        for action in actions:
            if not self.action_space.contains(action):
                raise ExpertError(
                    f"{type(self).__name__} returned the action {action!r}, which lies outside "
                    f"its action space {_describe(self.action_space)}. Clip or map the expert's "
                    "output into the env's action space (for Box spaces, np.clip to low/high)."
                )
        self._checked = True

    def check_label(self, action: Any) -> Any:
        """Cast one action to the action space's dtype and, on the first query, check it.

        Args:
            action: One action, as an expert computed it.

        Returns:
            The action in the space's dtype.

        Raises:
            ExpertError: If the first action checked lies outside the action space.
        """
        action = self._cast(np.asarray(action)[None])
        if not self._checked:
            self._check_actions(action)
        return action[0]


def _add_batch_dim(observation: Any) -> Any:
    if isinstance(observation, dict):
        return {key: np.asarray(value)[None] for key, value in observation.items()}
    return np.asarray(observation)[None]


class CallableExpert(Expert):
    """An expert given as a plain function of a batch of observations.

    Example:
        >>> import numpy as np, gymnasium as gym
        >>> expert = CallableExpert(lambda obs: (obs[:, 2] > 0).astype(int), gym.spaces.Discrete(2))
    """

    def __init__(
        self,
        function: Callable[[Any], Any],
        action_space: gym.Space[Any],
        batched: bool = True,
    ) -> None:
        """Wrap ``function``.

        Args:
            function: Maps a batch of observations to a batch of actions (or, with
                ``batched=False``, one observation to one action).
            action_space: The space of its actions.
            batched: Whether ``function`` takes a batch (the default) or a single observation.
        """
        if not callable(function):
            raise TypeError(f"CallableExpert needs a callable, got {function!r}.")
        super().__init__(action_space)
        self.function = function
        self.batched = batched

    def _label_batch(self, observations: Any) -> np.ndarray:
        if self.batched:
            return np.asarray(self.function(observations))
        if isinstance(observations, dict):
            n = len(next(iter(observations.values())))
            rows = [{k: v[i] for k, v in observations.items()} for i in range(n)]
        else:
            rows = list(observations)
        return np.asarray([self.function(row) for row in rows])


class SB3Expert(Expert):
    """An expert from a trained Stable-Baselines3 model or policy, queried deterministically."""

    def __init__(self, model: Any) -> None:
        """Wrap an SB3 ``BaseAlgorithm`` or ``BasePolicy``.

        Args:
            model: Anything with ``predict(obs, deterministic=True)`` and an ``action_space``.
        """
        if not hasattr(model, "predict") or not hasattr(model, "action_space"):
            raise TypeError(
                f"SB3Expert needs an SB3 model or policy (with predict and action_space), "
                f"got {type(model).__name__}."
            )
        super().__init__(model.action_space)
        self.model = model

    def _label_batch(self, observations: Any) -> np.ndarray:
        actions, _ = self.model.predict(observations, deterministic=True)
        return np.asarray(actions)


class EnvExpert(Expert):
    """The expert an env provides itself: ``env.unwrapped.expert_action()``.

    Privileged: it may read the simulator's true state, so it labels only with the env at hand
    (inside :class:`dagger_gym.wrappers.QueryExpert`, or through ``VecEnv.env_method``).
    """

    privileged = True

    def label(self, observation: Any, env: gym.Env[Any, Any] | None = None) -> Any:
        """Ask the env for the expert's action in its current state.

        Args:
            observation: Unused; the env's true state decides.
            env: The env whose ``unwrapped.expert_action()`` is called.

        Returns:
            The expert's action.
        """
        if env is None:
            raise ExpertError(
                "EnvExpert is privileged: it labels only with the env at hand. Wrap the env with "
                "dagger_gym.wrappers.QueryExpert, or call label(obs, env)."
            )
        return self.check_label(env.unwrapped.expert_action())  # type: ignore[attr-defined]

    def label_batch(self, observations: Any) -> np.ndarray:
        """Privileged experts cannot label observations alone.

        Raises:
            ExpertError: Always, with the way to label instead.
        """
        raise ExpertError(
            "EnvExpert reads the env's true state and cannot label bare observations; the "
            "trainer labels through QueryExpert or VecEnv.env_method('expert_action')."
        )


def as_expert(expert: Any, action_space: gym.Space[Any] | None = None) -> Expert:
    """Turn what a user passes as ``expert=`` into an :class:`Expert`.

    Accepted: an :class:`Expert`; an SB3 model or policy; the string ``"env"`` (the env's own
    ``expert_action()``); a plain callable on a batch of observations (``action_space`` then
    comes from the env).

    Args:
        expert: The user's expert.
        action_space: The env's action space, used for plain callables.

    Returns:
        An :class:`Expert`.
    """
    if isinstance(expert, Expert):
        return expert
    if isinstance(expert, str):
        if expert == "env":
            if action_space is None:
                raise ValueError("expert='env' needs the env's action space.")
            return EnvExpert(action_space)
        raise ValueError(
            f"Unknown expert {expert!r}: pass an Expert, an SB3 model, a callable, or 'env' "
            "(the env's own expert_action())."
        )
    if hasattr(expert, "predict") and hasattr(expert, "action_space"):
        return SB3Expert(expert)
    if callable(expert):
        if action_space is None:
            raise ValueError("A callable expert needs the action space of its actions.")
        return CallableExpert(expert, action_space)
    raise TypeError(
        f"Cannot use {type(expert).__name__} as an expert: pass a dagger_gym Expert, an SB3 "
        "model or policy, a callable on a batch of observations, or 'env'."
    )
