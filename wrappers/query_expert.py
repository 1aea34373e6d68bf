"""``QueryExpert``: label every observation the env returns with the expert's action."""

from __future__ import annotations

import os
import traceback
from typing import Any, SupportsFloat

import gymnasium as gym

from dagger_gym.experts import Expert, ExpertError, as_expert, check_action_space
from dagger_gym.info_keys import EXPERT_ACTION_KEY, EXPERT_ERROR_KEY

__all__ = ["EXPERT_ACTION_KEY", "EXPERT_ERROR_KEY", "QueryExpert", "expert_action_from"]


class QueryExpert(gym.Wrapper[Any, Any, Any, Any]):
    """Put the expert's action for the observation being returned into ``info``.

    (Or, with ``on_demand=True``, only when :meth:`query_expert` asks for it.)

    At ``reset`` and at every ``step``, ``info["expert_action"]`` is pi*(s) for the state whose
    observation is returned (reference Algorithm 4.1: D_i = {(s, pi*(s))}). The expert runs in
    the env's own process, so under ``SubprocVecEnv`` labels are computed in parallel in the
    workers, and privileged experts (planners reading the simulator) see the true state. Every
    label is checked against the action space (:meth:`Expert.check_labels`).

    With SB3's automatic resets, the label of a new episode's first observation arrives in
    ``VecEnv.reset_infos``; the step's own ``info`` then labels the terminal observation.

    Errors: by default an expert that raises (or returns a bad label) raises out of ``reset`` or
    ``step``, as any env error would; an :class:`~dagger_gym.experts.ExpertError` gets the env
    and the step prepended. Inside a ``SubprocVecEnv`` worker that would kill the worker, and
    the main process would only see ``EOFError`` or ``ConnectionResetError``; so a trainer
    builds its envs with ``defer_errors=True``: the observation is returned as usual, without a
    label, and ``info["expert_error"]`` holds the expert's formatted traceback, which the
    trainer's labeller (or :func:`expert_action_from`) raises as an ``ExpertError`` in the main
    process, with the env's index.

    Args:
        env: The env to label.
        expert: An :class:`~dagger_gym.experts.Expert`, an SB3 model, a callable on a batch of
            observations, or ``"env"`` for the env's own ``expert_action()``.
        defer_errors: Report the expert's exceptions in ``info["expert_error"]`` instead of
            raising them; only for envs read through a VecEnv whose infos are checked.
        on_demand: Label nothing by itself: the expert is asked only through
            :meth:`query_expert` (robot-gated trainers ask where their gate fires, so that an
            expert who is a person or a slow planner is only asked there). Between queries an
            expert with a ``watch(env)`` method (the human's window) is shown every step.

    Attributes:
        expert_queries: How many labels this wrapper has computed (since construction).
        episode_step: Steps since the last reset (0 at the reset's observation).
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        expert: Expert | Any = "env",
        defer_errors: bool = False,
        on_demand: bool = False,
    ) -> None:
        super().__init__(env)
        self.expert = as_expert(expert, env.action_space)
        check_action_space(self.expert, env.action_space)
        self.defer_errors = defer_errors
        self.on_demand = on_demand
        self.expert_queries = 0
        self.episode_step = 0
        self._observation: Any = None

    def _label(self, observation: Any, info: dict[str, Any]) -> dict[str, Any]:
        if self.on_demand:
            self._observation = observation
            watch = getattr(self.expert, "watch", None)
            if watch is not None:
                watch(self.env)
            return info
        return self._query(observation, info)

    def query_expert(self) -> dict[str, Any]:
        """Ask the expert now for the observation last returned (``on_demand`` mode).

        Returns:
            ``{"expert_action": label}``, or with ``defer_errors`` ``{"expert_error": report}``
            if the expert failed (read either with :func:`expert_action_from`).

        Raises:
            RuntimeError: Before the first reset.
        """
        if self._observation is None:
            raise RuntimeError("query_expert() needs an observation: call reset() first.")
        return self._query(self._observation, {})

    def _query(self, observation: Any, info: dict[str, Any]) -> dict[str, Any]:
        info = dict(info)
        try:
            info[EXPERT_ACTION_KEY] = self.expert.label(observation, self.env)
        except Exception as error:
            if self.defer_errors:
                info[EXPERT_ERROR_KEY] = self._report(error)
                return info
            if isinstance(error, ExpertError):
                raise ExpertError(f"{self._place()}: {error}").with_traceback(
                    error.__traceback__
                ) from None
            raise
        self.expert_queries += 1
        return info

    def _place(self) -> str:
        spec = self.env.spec
        name = spec.id if spec is not None else type(self.env.unwrapped).__name__
        return (
            f"In {name} at step {self.episode_step} of the episode (expert query "
            f"{self.expert_queries + 1} of this env)"
        )

    def _report(self, error: BaseException) -> str:
        lines = traceback.format_exception(type(error), error, error.__traceback__)
        return (
            f"{self._place()}, {self.expert!r} raised {type(error).__name__} in process "
            f"{os.getpid()}:\n{''.join(lines).rstrip()}"
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset and label the first observation."""
        observation, info = self.env.reset(seed=seed, options=options)
        self.episode_step = 0
        return observation, self._label(observation, info)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step and label the returned observation."""
        observation, reward, terminated, truncated, info = self.env.step(action)
        self.episode_step += 1
        return observation, reward, terminated, truncated, self._label(observation, info)


def expert_action_from(info: dict[str, Any], where: str = "the env") -> Any:
    """The label :class:`QueryExpert` put into ``info``; raise the expert's deferred error.

    Args:
        info: A ``reset`` or ``step`` info (``VecEnv.reset_infos[i]`` after an automatic reset).
        where: Names the env in the message, e.g. ``"env 3 of the VecEnv, at VecEnv step 12"``.

    Returns:
        ``info["expert_action"]``.

    Raises:
        ExpertError: If the expert failed in the env's process (with its traceback), or if the
            info holds no label.
    """
    report = info.get(EXPERT_ERROR_KEY)
    if report is not None:
        raise ExpertError(
            f"The expert failed in {where}. Its traceback, from the env's process:\n{report}"
        )
    try:
        return info[EXPERT_ACTION_KEY]
    except KeyError:
        raise ExpertError(
            f"The info of {where} holds no {EXPERT_ACTION_KEY!r}: wrap every env of the VecEnv "
            "in dagger_gym.wrappers.QueryExpert, or wrap none of them (the trainer then labels)."
        ) from None
