"""Transitions of the real system, and test episodes of a controller on it.

System identification needs (x, u, x', t) rather than (observation, expert label), so it keeps
its own small container, :class:`Transitions`: numpy columns, saved as a ``.npz`` read back
with ``allow_pickle=False``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from dagger_gym.atomic import atomic_file

__all__ = [
    "SOURCE_EXPLORATION",
    "SOURCE_POLICY",
    "Start",
    "Transitions",
    "collect",
    "collect_round",
    "evaluate_controller",
    "reset_start",
]

SOURCE_EXPLORATION = 0
"""``Transitions.sources`` of samples (s, a) ~ nu."""
SOURCE_POLICY = 1
"""``Transitions.sources`` of samples from the current policy's state distribution."""

_COLUMNS = ("states", "controls", "next_states", "steps", "rounds", "sources")


class Transitions:
    """(x, u, x', t) samples with the round and source (nu or policy) of each.

    Args:
        state_dim: n.
        control_dim: m.
    """

    def __init__(self, state_dim: int, control_dim: int) -> None:
        self.states = np.zeros((0, state_dim))
        self.controls = np.zeros((0, control_dim))
        self.next_states = np.zeros((0, state_dim))
        self.steps = np.zeros(0, dtype=np.int64)
        self.rounds = np.zeros(0, dtype=np.int64)
        self.sources = np.zeros(0, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.steps)

    def extend(self, other: Transitions) -> None:
        """Append ``other`` (aggregation: D <- D U D_i)."""
        for name in _COLUMNS:
            setattr(self, name, np.concatenate([getattr(self, name), getattr(other, name)]))

    def add_round(self, rows: Transitions, round_number: int) -> None:
        """Append a round's transitions (what a trainer's round loop calls once per round).

        Raises:
            ValueError: If ``rows`` are not all of round ``round_number``.
        """
        if len(rows) and not np.all(rows.rounds == round_number):
            raise ValueError(f"the transitions added as round {round_number} are of other rounds.")
        self.extend(rows)

    def select(self, mask: np.ndarray) -> Transitions:
        """The samples where ``mask`` holds (a boolean mask or indices)."""
        out = Transitions(self.states.shape[1], self.controls.shape[1])
        for name in _COLUMNS:
            setattr(out, name, getattr(self, name)[mask])
        return out

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the columns to ``path``, atomically (:func:`~dagger_gym.atomic.atomic_file`)."""
        path = Path(path)
        with atomic_file(path) as handle:
            np.savez(handle, **{name: getattr(self, name) for name in _COLUMNS})
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Transitions:
        """Read transitions saved by :meth:`save` (no pickle).

        Raises:
            ValueError: For a file that lacks a column or whose columns disagree.
        """
        with np.load(path, allow_pickle=False) as data:
            missing = [name for name in _COLUMNS if name not in data.files]
            if missing:
                raise ValueError(f"{path} is not a transitions file: it lacks {missing}.")
            columns = {name: np.array(data[name]) for name in _COLUMNS}
        lengths = {len(value) for value in columns.values()}
        if len(lengths) != 1:
            raise ValueError(f"{path} holds columns of different lengths: {sorted(lengths)}.")
        out = cls(columns["states"].shape[1], columns["controls"].shape[1])
        for name, value in columns.items():
            setattr(out, name, value)
        return out


def _clip(env: gym.Env[Any, Any], action: np.ndarray) -> np.ndarray:
    space = env.action_space
    if isinstance(space, gym.spaces.Box):
        return np.clip(action, space.low, space.high)
    return action


Start = Callable[[gym.Env[Any, Any], np.random.Generator, int], tuple[np.ndarray, int, int]]
"""Where an episode starts: (env, rng, horizon) -> (first observation, its step, steps to run)."""


def reset_start(
    env: gym.Env[Any, Any], rng: np.random.Generator, horizon: int
) -> tuple[np.ndarray, int, int]:
    """The task's own reset state (seeded from ``rng``) at step 0, for the whole horizon."""
    obs, _ = env.reset(seed=int(rng.integers(2**31 - 1)))
    return np.asarray(obs, dtype=np.float64), 0, horizon


def collect(
    env: gym.Env[Any, Any],
    behaviour: Callable[[gym.Env[Any, Any], np.ndarray, int, np.random.Generator], np.ndarray],
    n_transitions: int,
    rng: np.random.Generator,
    horizon: int,
    round_number: int = 0,
    source: int = SOURCE_EXPLORATION,
    start: Start = reset_start,
) -> tuple[Transitions, int]:
    """Run ``behaviour`` on the real system from fresh episodes until ``n_transitions`` are seen.

    Each episode begins where ``start`` puts it (by default the task's reset state, seeded
    from ``rng``, at step 0; nu_t starts near the target at a random step) and runs until it
    terminates (a failure), is truncated, reaches ``horizon`` or runs the steps ``start``
    allows. The control recorded is the one the system executed (clipped to the action space).

    Returns:
        The transitions and the number of failures (terminated episodes).
    """
    n = int(np.prod(env.observation_space.shape))
    m = int(np.prod(env.action_space.shape))
    rows: dict[str, list[Any]] = {name: [] for name in _COLUMNS[:4]}
    failures = 0
    while len(rows["steps"]) < n_transitions:
        obs, first, length = start(env, rng, horizon)
        for t in range(first, min(first + length, horizon)):
            action = _clip(env, np.asarray(behaviour(env, obs, t, rng), dtype=np.float64))
            next_obs, _, terminated, truncated, _ = env.step(action.astype(env.action_space.dtype))
            next_obs = np.asarray(next_obs, dtype=np.float64)
            for name, value in zip(_COLUMNS[:4], (obs, action, next_obs, t), strict=True):
                rows[name].append(value)
            obs = next_obs
            failures += int(terminated)
            if terminated or truncated or len(rows["steps"]) >= n_transitions:
                break
    out = Transitions(n, m)
    out.states = np.array(rows["states"]).reshape(-1, n)
    out.controls = np.array(rows["controls"]).reshape(-1, m)
    out.next_states = np.array(rows["next_states"]).reshape(-1, n)
    out.steps = np.array(rows["steps"], dtype=np.int64)
    out.rounds = np.full(len(out.steps), round_number, dtype=np.int64)
    out.sources = np.full(len(out.steps), source, dtype=np.int64)
    return out, failures


def collect_round(
    env: gym.Env[Any, Any],
    exploration: Any,
    policy: Callable[[gym.Env[Any, Any], np.ndarray, int, np.random.Generator], np.ndarray],
    sizes: tuple[int, int],
    rng: np.random.Generator,
    horizon: int,
    round_number: int,
) -> tuple[Transitions, int]:
    """A round's data (Algorithms 4.3, 4.4): samples of nu, then of the current policy.

    nu's episodes start where its ``start`` puts them; the policy's at the task's reset states.

    Args:
        env: The real system.
        exploration: nu, an :class:`~dagger_gym.sysid.ExplorationDistribution` (its ``start``
            places its episodes).
        policy: The current controller as a behaviour.
        sizes: Transitions from nu and from the policy.
        rng: The trainer's generator.
        horizon: Steps per episode.
        round_number: Recorded with each transition.

    Returns:
        The transitions (nu's first) and the number of failed episodes.
    """
    from_nu, from_policy = sizes
    data, failures = collect(
        env,
        exploration,
        from_nu,
        rng,
        horizon,
        round_number,
        SOURCE_EXPLORATION,
        start=exploration.start,
    )
    if from_policy:
        ours, ours_failed = collect(
            env, policy, from_policy, rng, horizon, round_number, SOURCE_POLICY
        )
        data.extend(ours)
        failures += ours_failed
    return data, failures


def evaluate_controller(
    env: gym.Env[Any, Any],
    act: Callable[[gym.Env[Any, Any], np.ndarray, int], np.ndarray],
    n_episodes: int,
    seed: int,
    horizon: int,
) -> dict[str, float]:
    """Average cost of ``act`` on test episodes of the real system (seeds seed, seed+1, ...).

    The cost of an episode is the sum of ``info["cost"]`` over its steps (a failure ends it
    with the task's failure cost).

    Returns:
        ``mean_cost``, ``std_cost``, ``failures`` (episodes that terminated) and
        ``mean_ep_length``.
    """
    costs, lengths, failures = [], [], 0
    for episode in range(n_episodes):
        obs, _ = env.reset(seed=seed + episode)
        total, length = 0.0, 0
        for t in range(horizon):
            action = _clip(env, np.asarray(act(env, np.asarray(obs, np.float64), t), np.float64))
            obs, reward, terminated, truncated, info = env.step(
                action.astype(env.action_space.dtype)
            )
            total += float(info["cost"]) if "cost" in info else -float(reward)
            length += 1
            if terminated or truncated:
                failures += int(terminated)
                break
        costs.append(total)
        lengths.append(length)
    return {
        "mean_cost": float(np.mean(costs)),
        "std_cost": float(np.std(costs)),
        "failures": float(failures),
        "mean_ep_length": float(np.mean(lengths)),
    }
