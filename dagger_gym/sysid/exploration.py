"""Exploration distributions nu of system identification (reference §4.3, Figure 19).

A distribution is a way to start episodes on the real system and a behaviour to run in them:
the transitions it produces are samples (s, a) ~ nu with s' ~ T_sa (Algorithms 4.3 and 4.4
"sample (s, a) ~ nu" and restart the system there). The reference's three:

- ``"t"`` (nu_t, "an exploration distribution which is gaussian noise centered around the
  desired trajectory"): a step t drawn uniformly from the horizon, a start state
  x ~ N(x_ref(t), diag(state_std^2)) set through ``env.reset(options={"t": t, "state": x})``,
  then ``segment_length`` steps of controls u ~ N(u_ref(t), noise_std^2 I). Its states are near
  the target at every step of the horizon, whatever the open-loop system does.
  The former open-loop variant (u_ref(t) plus noise from the task's reset state for whole
  episodes) was dropped: on an unstable system it leaves the target within a few steps (H4
  measured it leaving the funnel and never reaching its late steps), so its data describe
  states no controller visits and the time-varying model gets no data at late steps. It is
  not kept: the reset option is what makes nu_t the reference's distribution, and a task
  without it gets a TypeError that says so.
- ``"e"`` (nu_e): the expert controller, ``env.unwrapped.expert_action()`` (LQR on the true model
  linearised about the target), from the task's reset states.
- ``"en"`` (nu_en): the expert with Gaussian noise added to its controls, from the reset states.
- ``"u"`` (no expert, no restarts): the task's first target control held, plus noise, from the
  reset states: the start of model compression (reference §5.4), the same controls iLQR is
  started from (:class:`HeldControlExploration`).

Noise is ``noise_std`` per control (actions are then clipped to the action space).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from dagger_gym.naming import did_you_mean
from dagger_gym.sysid.transitions import reset_start

__all__ = [
    "EXPLORATIONS",
    "Behaviour",
    "ExpertExploration",
    "ExplorationDistribution",
    "HeldControlExploration",
    "NoisyExpertExploration",
    "TargetExploration",
    "make_exploration",
]

Behaviour = Callable[[gym.Env[Any, Any], np.ndarray, int, np.random.Generator], np.ndarray]
"""Who acts: (env, observation, time step, rng) -> action."""


def _check_noise(noise_std: float, name: str = "noise_std") -> float:
    if not np.isfinite(noise_std) or noise_std < 0:
        raise ValueError(f"{name} must be a number >= 0, got {noise_std!r}.")
    return float(noise_std)


class ExplorationDistribution:
    """A state-action distribution nu: where episodes start, and the behaviour run in them."""

    name = "nu"

    def start(
        self, env: gym.Env[Any, Any], rng: np.random.Generator, horizon: int
    ) -> tuple[np.ndarray, int, int]:
        """Start an episode: the task's reset state at step 0, run for the whole horizon.

        Returns:
            The first observation, its time step and the number of steps to run.
        """
        return reset_start(env, rng, horizon)

    def action(
        self, env: gym.Env[Any, Any], obs: np.ndarray, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        """The behaviour's action at ``obs`` (time step ``t``)."""
        raise NotImplementedError

    def __call__(
        self, env: gym.Env[Any, Any], obs: np.ndarray, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        """The action (a distribution is a behaviour: see :data:`Behaviour`)."""
        return self.action(env, obs, t, rng)

    def hyperparameters(self) -> dict[str, Any]:
        """The constructor arguments (saved with a model)."""
        return {}


class TargetExploration(ExplorationDistribution):
    """nu_t: Gaussian noise about the desired trajectory, in states and in controls.

    Each episode starts at a step t drawn uniformly from [0, horizon - 1], in a state
    x ~ N(x_ref(t), diag(state_std^2)) (``env.reset(options={"t": t, "state": x})``), and runs
    ``segment_length`` steps (fewer at the horizon's end) of u ~ N(u_ref(t), noise_std^2 I).
    Short segments keep the states near the target (an unstable system drifts away from it
    open loop) while the system's own response still spreads them.

    Args:
        noise_std: Standard deviation of the noise on each control.
        state_std: Standard deviation of the start state about x_ref(t): a number for every
            observation entry, or one per entry.
        segment_length: Steps run from each start (1: independent samples (s, a) ~ nu).

    Raises:
        ValueError: For a negative or non-finite standard deviation or a segment length < 1.
    """

    name = "t"

    def __init__(
        self,
        noise_std: float = 0.1,
        state_std: float | list[float] | np.ndarray = 0.1,
        segment_length: int = 5,
    ) -> None:
        self.noise_std = _check_noise(noise_std)
        spread = np.asarray(state_std, dtype=np.float64)
        if spread.ndim > 1 or not np.all(np.isfinite(spread)) or np.any(spread < 0):
            raise ValueError(
                "state_std must be a number >= 0 or a list of them (one per observation "
                f"entry), got {state_std!r}."
            )
        self.state_std = spread
        if (
            isinstance(segment_length, bool)
            or not isinstance(segment_length, int | np.integer)
            or segment_length < 1
        ):
            raise ValueError(
                f"segment_length must be an integer >= 1 (steps per start), got {segment_length!r}."
            )
        self.segment_length = int(segment_length)

    def start(
        self, env: gym.Env[Any, Any], rng: np.random.Generator, horizon: int
    ) -> tuple[np.ndarray, int, int]:
        """Reset at a random step t in a state drawn about x_ref(t).

        Raises:
            ValueError: If ``state_std`` has another length than the observation.
            TypeError: If the env cannot start at a given step and state.
        """
        t = int(rng.integers(horizon))
        x_ref = np.asarray(env.unwrapped.target(t)[0], dtype=np.float64)  # type: ignore[attr-defined]
        if self.state_std.ndim == 1 and self.state_std.shape != x_ref.shape:
            raise ValueError(
                f"state_std has {len(self.state_std)} entries; the observation has {len(x_ref)}."
            )
        state = x_ref + self.state_std * rng.standard_normal(x_ref.shape)
        try:
            obs, _ = env.reset(seed=int(rng.integers(2**31 - 1)), options={"t": t, "state": state})
        except (TypeError, ValueError) as error:
            raise TypeError(
                "nu_t restarts the system at states near the target: "
                f"{type(env.unwrapped).__name__}.reset must accept options={{'t': step, "
                f"'state': observation}} ({error}). Use exploration 'e' or 'en' otherwise."
            ) from error
        return np.asarray(obs, dtype=np.float64), t, min(self.segment_length, horizon - t)

    def action(
        self, env: gym.Env[Any, Any], obs: np.ndarray, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        """The target control plus noise."""
        u_ref = np.asarray(env.unwrapped.target(t)[1], dtype=np.float64)  # type: ignore[attr-defined]
        return u_ref + self.noise_std * rng.standard_normal(u_ref.shape)

    def hyperparameters(self) -> dict[str, Any]:
        """The noise levels and the segment length."""
        return {
            "noise_std": self.noise_std,
            "state_std": self.state_std.tolist(),
            "segment_length": self.segment_length,
        }


class ExpertExploration(ExplorationDistribution):
    """nu_e: the expert controller's own state-action distribution."""

    name = "e"

    def action(
        self, env: gym.Env[Any, Any], obs: np.ndarray, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        """The expert's action in the env's current state."""
        return np.asarray(env.unwrapped.expert_action(), dtype=np.float64)  # type: ignore[attr-defined]


class NoisyExpertExploration(ExplorationDistribution):
    """nu_en: the expert plus N(0, noise_std^2 I) in its controls.

    Args:
        noise_std: Standard deviation of the noise on each control.
    """

    name = "en"

    def __init__(self, noise_std: float = 0.1) -> None:
        self.noise_std = _check_noise(noise_std)

    def action(
        self, env: gym.Env[Any, Any], obs: np.ndarray, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        """The expert's action plus noise."""
        u = np.asarray(env.unwrapped.expert_action(), dtype=np.float64)  # type: ignore[attr-defined]
        return u + self.noise_std * rng.standard_normal(u.shape)

    def hyperparameters(self) -> dict[str, Any]:
        """The noise level."""
        return {"noise_std": self.noise_std}


class HeldControlExploration(NoisyExpertExploration):
    """``"u"``: the task's first target control u_ref(0), held, plus N(0, noise_std^2 I).

    Open loop from the task's reset states, with no expert and no restarts: what a controller
    knows before any model (a hover trim for the helicopter). Model compression (reference
    §5.4, :class:`~dagger_gym.trainers.sysid.DAggerModelCompression`) starts from it, as iLQR
    is started from those controls.

    Args:
        noise_std: Standard deviation of the noise on each control.
    """

    name = "u"

    def action(
        self, env: gym.Env[Any, Any], obs: np.ndarray, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        """u_ref(0) plus noise."""
        u = np.asarray(env.unwrapped.target(0)[1], dtype=np.float64)  # type: ignore[attr-defined]
        return u + self.noise_std * rng.standard_normal(u.shape)


EXPLORATIONS: dict[str, type[ExplorationDistribution]] = {
    "t": TargetExploration,
    "e": ExpertExploration,
    "en": NoisyExpertExploration,
    "u": HeldControlExploration,
}
"""The reference's exploration distributions by their Figure 19 subscripts, and ``"u"``."""


def make_exploration(
    exploration: str | ExplorationDistribution, **kwargs: Any
) -> ExplorationDistribution:
    """An exploration distribution from its name (``"t"``, ``"e"``, ``"en"``) or an instance.

    Raises:
        ValueError: For an unknown name (naming the closest) or kwargs with an instance.
        TypeError: For anything else.
    """
    if isinstance(exploration, ExplorationDistribution):
        if kwargs:
            raise ValueError("exploration_kwargs apply to a name, not to a distribution instance.")
        return exploration
    if not isinstance(exploration, str):
        raise TypeError(
            "exploration must be 't', 'e', 'en' or an ExplorationDistribution, got "
            f"{type(exploration).__name__}."
        )
    if exploration not in EXPLORATIONS:
        hint = did_you_mean(exploration, EXPLORATIONS)
        raise ValueError(
            f"unknown exploration {exploration!r}.{hint} Choose 't' (noise about the target "
            "trajectory), 'e' (the expert), 'en' (the expert with noisy controls) or 'u' (the "
            "first target control held, with noise)."
        )
    cls = EXPLORATIONS[exploration]
    if cls is ExpertExploration and kwargs:
        raise ValueError(f"exploration 'e' takes no arguments, got {sorted(kwargs)}.")
    accepted = set(inspect.signature(cls).parameters)
    unknown = sorted(set(kwargs) - accepted)
    if unknown:
        raise ValueError(f"exploration {exploration!r} takes {sorted(accepted)}, not {unknown}.")
    return cls(**kwargs)
