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

import warnings
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from dagger_gym.experts.checks import LabelProblem, WhereLabel, make_label_check, show_label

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
    """An expert that does not fit the env it labels, returned a bad label, or failed.

    Raised for a wrong action space (at construction), for any label outside the action space
    (at every query, not only the first), and by the trainer's labeller for an expert that
    raised inside a VecEnv worker (with the worker's traceback). The message names the expert
    and, where known, the env index, the step and the bad value.
    """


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

    Subclasses implement :meth:`_label_batch` (observation experts) or :meth:`_label`
    (privileged experts, with ``privileged = True``). Every label the public methods return is
    checked against the action space, vectorised over the batch (:mod:`dagger_gym.experts.checks`
    says what is refused), so that an expert returning a NaN, an out-of-range class or a badly
    shaped label at its 10,000th query fails there, with a message naming the expert and the
    value, rather than silently poisoning the aggregated dataset. ``Box`` labels outside the
    bounds (finite ones) are clipped into them, with a warning the first time.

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
        self._warned_clip = False
        self.action_space = action_space

    @property
    def action_space(self) -> gym.Space[Any]:
        """The space the expert's actions lie in (setting it rebuilds the label check)."""
        return self._action_space

    @action_space.setter
    def action_space(self, space: gym.Space[Any]) -> None:
        if not isinstance(space, gym.Space):
            raise TypeError(
                f"An expert needs a gymnasium.spaces.Space as action_space, got {space!r}."
            )
        self._action_space = space
        self._label_check = make_label_check(space, self._warn_clipped).check

    def __repr__(self) -> str:
        return f"{type(self).__name__}(action_space={self.action_space})"

    def label(self, observation: Any, env: gym.Env[Any, Any] | None = None) -> Any:
        """The expert's action for one observation (and, for privileged experts, the env).

        Args:
            observation: One observation, as the env returned it.
            env: The env the observation comes from; privileged experts read its true state.

        Returns:
            One action of ``action_space``, in its dtype.

        Raises:
            ExpertError: If the label does not belong to the action space.
        """
        if self.privileged:
            raw = np.asarray(self._label(observation, env))[None]
        else:
            raw = self._label_batch(_add_batch_dim(observation))
        try:  # check_labels inlined: this runs at every env step under QueryExpert
            return self._label_check(raw, 1)[0]
        except LabelProblem as problem:
            raise ExpertError(self._bad_label_message(problem, 1, None)) from None

    def label_batch(self, observations: Any, where: WhereLabel | None = None) -> np.ndarray:
        """The expert's actions for a batch of observations (leading axis: the batch).

        Args:
            observations: An array (or a dict of arrays, for Dict spaces) with a batch axis.
            where: Names a row of the batch in error messages (see :meth:`check_labels`).

        Returns:
            An array of actions, one row per observation.

        Raises:
            ExpertError: At the first label that does not belong to the action space.
        """
        n_rows = _batch_size(observations)
        return self.check_labels(self._label_batch(observations), n_rows, where)

    def _label_batch(self, observations: Any) -> Any:
        raise NotImplementedError(
            f"{type(self).__name__} is a privileged expert: it labels through label(obs, env)."
        )

    def _label(self, observation: Any, env: gym.Env[Any, Any] | None) -> Any:
        raise NotImplementedError(
            f"{type(self).__name__} sets privileged = True but does not implement _label(obs, "
            "env); observation experts implement _label_batch(observations) instead."
        )

    def check_labels(
        self, actions: Any, n_rows: int, where: WhereLabel | None = None
    ) -> np.ndarray:
        """Cast a batch of labels to the action space's dtype and check every one of them.

        Args:
            actions: The labels, one row per observation.
            n_rows: How many labels are due (the batch size of the observations).
            where: Maps the row of a bad label (None: the whole batch) to a phrase for the
                message, e.g. ``lambda row: f"for env {row} at VecEnv step 12"``.

        Returns:
            The labels as an array of the space's dtype, shape ``(n_rows, *space.shape)``
            (``Box`` labels clipped into the bounds).

        Raises:
            ExpertError: At the first bad label, naming the expert, the label and its place.
        """
        try:
            return self._label_check(actions, n_rows)
        except LabelProblem as problem:
            raise ExpertError(self._bad_label_message(problem, n_rows, where)) from None

    def check_label(self, action: Any, where: str | None = None) -> Any:
        """Cast one label to the action space's dtype and check it.

        Args:
            action: One action, as an expert computed it.
            where: A phrase placing the label in error messages (``"at step 7 of env 2"``).

        Returns:
            The action in the space's dtype.

        Raises:
            ExpertError: If the action does not belong to the action space.
        """
        place = None if where is None else (lambda _row: where)
        return self.check_labels(np.asarray(action)[None], 1, place)[0]

    def _bad_label_message(
        self, problem: LabelProblem, n_rows: int, where: WhereLabel | None
    ) -> str:
        if where is not None:
            place = where(problem.row)
        elif problem.row is None:
            place = f"for a batch of {n_rows} observations"
        elif n_rows == 1:
            place = "for the observation"
        else:
            place = f"for observation {problem.row} of a batch of {n_rows}"
        return (
            f"{self!r} returned {show_label(problem.value)} {place}: {problem.reason}. An expert "
            f"must return one action of {_describe(self.action_space)} per observation, at "
            "every query: fix the expert, or map its output into the space (np.clip to "
            "low/high for Box, integers in range for discrete spaces)."
        )

    def _warn_clipped(self, row: int, action: np.ndarray) -> None:
        if self._warned_clip:
            return
        self._warned_clip = True
        warnings.warn(
            f"{self!r} returned {show_label(action)}, outside the bounds of "
            f"{_describe(self.action_space)}; its Box labels are clipped into the bounds (the "
            "env executes a clipped action too). This warning is shown once per expert.",
            UserWarning,
            stacklevel=5,
        )


def _batch_size(observations: Any) -> int:
    if isinstance(observations, dict):
        observations = next(iter(observations.values()))
    return len(observations)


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

    def __repr__(self) -> str:
        name = getattr(self.function, "__qualname__", None) or repr(self.function)
        return f"CallableExpert(function={name}, action_space={self.action_space})"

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

    def __repr__(self) -> str:
        return f"SB3Expert(model={type(self.model).__name__}, action_space={self.action_space})"

    def _label_batch(self, observations: Any) -> np.ndarray:
        actions, _ = self.model.predict(observations, deterministic=True)
        return np.asarray(actions)


class EnvExpert(Expert):
    """The expert an env provides itself: ``env.unwrapped.expert_action()``.

    Privileged: it may read the simulator's true state, so it labels only with the env at hand
    (inside :class:`dagger_gym.wrappers.QueryExpert`, or through ``VecEnv.env_method``).
    """

    privileged = True

    def _label(self, observation: Any, env: gym.Env[Any, Any] | None) -> Any:
        """Ask the env for the expert's action in its current state (the observation is unused)."""
        if env is None:
            raise ExpertError(
                "EnvExpert is privileged: it labels only with the env at hand. Wrap the env with "
                "dagger_gym.wrappers.QueryExpert, or call label(obs, env)."
            )
        return env.unwrapped.expert_action()  # type: ignore[attr-defined]

    def label_batch(self, observations: Any, where: WhereLabel | None = None) -> np.ndarray:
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
                raise ValueError(
                    "expert='env' labels with the env's own expert_action(), and no env was "
                    "given: pass env= as well (load(path, env=..., expert='env'))."
                )
            return EnvExpert(action_space)
        raise ValueError(
            f"Unknown expert {expert!r}: pass an Expert, an SB3 model, a callable, or 'env' "
            "(the env's own expert_action())."
        )
    if hasattr(expert, "predict") and hasattr(expert, "action_space"):
        return SB3Expert(expert)
    if callable(expert):
        if action_space is None:
            raise ValueError(
                "A callable expert needs the action space of its actions, which comes from the "
                "env, and no env was given: pass env= as well (load(path, env=..., expert=...), "
                "resume(folder, env=..., expert=...)), or pass "
                "dagger_gym.experts.CallableExpert(your_function, action_space)."
            )
        return CallableExpert(expert, action_space)
    raise TypeError(
        f"Cannot use {type(expert).__name__} as an expert: pass a dagger_gym Expert, an SB3 "
        "model or policy, a callable on a batch of observations, or 'env'."
    )
