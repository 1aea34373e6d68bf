"""Evaluation of the learner after each round (Algorithm 4.1: "return best pi_hat_i on validation").

The learner itself (not the round's mixture with the expert) is run deterministically on an
evaluation env. Episode ``k`` of an evaluation always starts from ``reset(seed=seed + k)``, so
rounds are compared on the same start states, and a score depends neither on how many envs run
the episodes nor on the round. The episodes run side by side in one VecEnv (by default one env
per episode), so a step of all of them costs one forward pass of the policy, not one per
episode, and an SB3 policy's pass is its network's forward alone
(:func:`~dagger_gym.policies.lean.lean_predictor`: ``predict``'s actions without its per-call
mode switch, checks and distribution; other policies go through ``predict``). Besides the
return, the task's own metrics are averaged: an env reports them at an episode's end in
``info["task_metrics"]`` (``"weight"`` there is how much the episode counts, e.g. a word's
number of characters, so the handwriting task's mean is the character accuracy).
"""

from __future__ import annotations

import contextlib
import warnings
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, is_vecenv_wrapped

from dagger_gym.info_keys import TASK_METRICS_KEY
from dagger_gym.policies.lean import lean_predictor

__all__ = ["EVALUATION_SEED_OFFSET", "EvaluationEpisodes", "RoundEvaluator", "evaluation_seed"]

EVALUATION_SEED_OFFSET = 10_000
"""Evaluation episodes are seeded apart from the training envs (``seed + j``)."""


def evaluation_seed(seed: int | None) -> int:
    """The seed of a run's evaluation episodes (episode k starts from ``reset(seed=... + k)``).

    Every trainer tests each round's predictor on the same episodes, so that rounds are
    compared on equal terms and a resumed run scores as the uninterrupted one would.
    """
    return EVALUATION_SEED_OFFSET + (0 if seed is None else int(seed))


MAX_DEFAULT_ENVS = 64
"""Envs of the default evaluation VecEnv at most (more episodes run in successive waves)."""


@dataclass
class EvaluationEpisodes:
    """The episodes of one evaluation, in episode order (episode ``k`` had seed ``seed + k``).

    In ``"all"`` mode (an env walking a fixed list), the order is env by env.
    """

    rewards: list[float] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    metrics: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    """Task metric -> one ``(value, weight)`` per episode that reported it."""

    def extend(self, other: EvaluationEpisodes) -> None:
        """Append the episodes of ``other`` after these."""
        self.rewards += other.rewards
        self.lengths += other.lengths
        for key, pairs in other.metrics.items():
            self.metrics.setdefault(key, []).extend(pairs)

    def summary(self) -> dict[str, float]:
        """``eval_mean_reward``, ``eval_std_reward``, ``eval_mean_ep_length``, ``eval_<metric>``."""
        stats = {
            "eval_mean_reward": float(np.mean(self.rewards)),
            "eval_std_reward": float(np.std(self.rewards)),
            "eval_mean_ep_length": float(np.mean(self.lengths)),
        }
        for key, pairs in self.metrics.items():
            values, weights = np.asarray(pairs, dtype=np.float64).T
            stats[f"eval_{key}"] = float(np.average(values, weights=weights))
        return stats


class RoundEvaluator:
    """Builds the evaluation env once and scores a policy on it.

    Args:
        source: ``None`` (a fresh copy of the training task, from its spec), an env id, a
            Gymnasium env or a VecEnv.
        env_kwargs: Arguments that override the task's for the default env (held-out folds).
        n_episodes: Episodes per evaluation, or ``"all"``: one pass over an env that walks a
            fixed list of episodes and says how many with ``episodes_per_pass``.
        n_envs: Envs of the default VecEnv (default: one per episode, at most
            :data:`MAX_DEFAULT_ENVS`; 1 for ``"all"``). Scores do not depend on it.
        seed: Seed of episode 0 (episode ``k`` is reset with ``seed + k``).
    """

    def __init__(
        self,
        source: Any,
        env_kwargs: dict[str, Any],
        n_episodes: int | str,
        n_envs: int | None,
        seed: int,
    ) -> None:
        self.source = source
        self.env_kwargs = env_kwargs
        self.n_episodes = n_episodes
        self.n_envs = n_envs
        self.seed = seed
        self.env: VecEnv | None = None
        self._monitored = False

    def _build(self, training_env: VecEnv) -> VecEnv:
        source = self.source
        if isinstance(source, VecEnv):
            return source
        if isinstance(source, gym.Env):
            return DummyVecEnv([lambda: Monitor(source)])
        n_envs = self.n_envs or (
            1 if self.n_episodes == "all" else max(1, min(int(self.n_episodes), MAX_DEFAULT_ENVS))
        )
        if isinstance(source, str):
            return make_vec_env(source, n_envs=n_envs, env_kwargs=self.env_kwargs)
        spec = training_env.get_attr("spec", [0])[0]
        if spec is None:
            raise ValueError(
                "Cannot build an evaluation env: the training env has no spec. Pass eval_env=... "
                "or n_eval_episodes=0."
            )
        kwargs = {**spec.kwargs, **self.env_kwargs}
        return make_vec_env(spec.id, n_envs=n_envs, env_kwargs=kwargs)

    def _environment(self, training_env: VecEnv) -> VecEnv:
        if self.env is None:
            self.env = self._build(training_env)
            self._monitored = bool(
                is_vecenv_wrapped(self.env, VecMonitor) or self.env.env_is_wrapped(Monitor)[0]
            )
            if not self._monitored:
                warnings.warn(
                    "The evaluation env is not wrapped with a Monitor: the episode returns and "
                    "lengths are those seen after every other wrapper. Wrap the env in "
                    "stable_baselines3.common.monitor.Monitor to report the task's own.",
                    UserWarning,
                    stacklevel=3,
                )
        return self.env

    def run_episodes(self, policy: Any, training_env: VecEnv) -> EvaluationEpisodes:
        """Run the evaluation's episodes deterministically and return them one by one.

        Args:
            policy: Anything with SB3's ``predict`` (its ``state`` is passed back with
                ``episode_start``, as ``evaluate_policy`` does, for policies that carry one);
                SB3 policies that keep ``BasePolicy.predict`` act through the lean path, with
                the same actions.
            training_env: The training VecEnv (its spec builds the default evaluation env).

        Returns:
            The episodes, episode ``k`` (reset with ``seed + k``) at position ``k``.
        """
        seeded_draws = getattr(policy, "seeded_draws", None)  # mixtures: the same draws each round
        with seeded_draws(self.seed) if callable(seeded_draws) else contextlib.nullcontext():
            return self._run_episodes(policy, training_env)

    def _run_episodes(self, policy: Any, training_env: VecEnv) -> EvaluationEpisodes:
        env = self._environment(training_env)
        n_envs = env.num_envs
        episodes = EvaluationEpisodes()
        if self.n_episodes == "all":
            # One pass over a fixed list: the env, seeded once, decides which episode comes next.
            n_episodes = int(sum(env.get_attr("episodes_per_pass")))
            env.seed(self.seed)
            targets = np.array([(n_episodes + i) // n_envs for i in range(n_envs)])
            return self._play(policy, env, targets)
        n_episodes = int(self.n_episodes)
        for offset in range(0, n_episodes, n_envs):
            # Env i of this wave runs episode offset + i: VecEnv.seed gives env i seed + i.
            env.seed(self.seed + offset)
            targets = (np.arange(n_envs) < n_episodes - offset).astype(np.int64)
            episodes.extend(self._play(policy, env, targets))
        return episodes

    def evaluate(self, policy: Any, training_env: VecEnv) -> dict[str, float]:
        """Run ``policy`` deterministically; returns ``eval_*`` statistics.

        Args:
            policy: Anything with SB3's ``predict``.
            training_env: The training VecEnv (its spec builds the default evaluation env).

        Returns:
            ``eval_mean_reward``, ``eval_std_reward``, ``eval_mean_ep_length`` and one
            ``eval_<metric>`` per task metric (averaged with the metrics' ``weight``).
        """
        return self.run_episodes(policy, training_env).summary()

    def _play(self, policy: Any, env: VecEnv, targets: np.ndarray) -> EvaluationEpisodes:
        """Step every env until env ``i`` has finished ``targets[i]`` episodes.

        The bookkeeping is ``evaluate_policy``'s: with a Monitor, an episode ends (and its
        return is the Monitor's) only where ``info`` has ``"episode"``, so a wrapper's early
        "done" (a lost life) does not end it; without one, every "done" ends it.
        """
        n_envs = env.num_envs
        per_env = [EvaluationEpisodes() for _ in range(n_envs)]
        counts = np.zeros(n_envs, dtype=np.int64)
        returns = np.zeros(n_envs)
        lengths = np.zeros(n_envs, dtype=np.int64)
        observations = env.reset()
        states = None
        episode_starts = np.ones(n_envs, dtype=bool)
        lean = lean_predictor(policy)  # predict's actions without its per-call work, or None
        running = bool((counts < targets).any())
        while running:
            if lean is not None:
                actions = lean(observations)
            else:
                actions, states = policy.predict(
                    observations, state=states, episode_start=episode_starts, deterministic=True
                )
            observations, rewards, dones, infos = env.step(actions)
            returns += rewards
            lengths += 1
            dones = np.asarray(dones, dtype=bool)
            if dones.any():  # the bookkeeping of episode ends, only at the steps that have them
                for i in np.flatnonzero(dones & (counts < targets)):
                    if self._record(per_env[i], infos[i], float(returns[i]), int(lengths[i])):
                        counts[i] += 1
                returns[dones] = 0.0
                lengths[dones] = 0
                running = bool((counts < targets).any())
            if lean is None:
                episode_starts = dones.copy()
        episodes = EvaluationEpisodes()
        for env_episodes in per_env:
            episodes.extend(env_episodes)
        return episodes

    def _record(
        self, episodes: EvaluationEpisodes, info: dict[str, Any], ret: float, length: int
    ) -> bool:
        """Record a "done" of one env; returns whether it ended an episode."""
        if TASK_METRICS_KEY in info:
            weight = float(info[TASK_METRICS_KEY].get("weight", 1.0))
            for key, value in info[TASK_METRICS_KEY].items():
                if key != "weight":
                    episodes.metrics.setdefault(key, []).append((float(value), weight))
        if self._monitored:
            if "episode" not in info:
                return False
            ret, length = float(info["episode"]["r"]), int(info["episode"]["l"])
        episodes.rewards.append(ret)
        episodes.lengths.append(length)
        return True
