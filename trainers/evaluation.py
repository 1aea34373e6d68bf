"""Evaluation of the learner after each round (Algorithm 4.1: "return best pi_hat_i on validation").

The learner itself (not the round's mixture with the expert) is run deterministically on an
evaluation env, from the same seeds every round so that rounds are compared on the same start
states. Besides the return, the task's own metrics are averaged: an env reports them at an
episode's end in ``info["task_metrics"]`` (``"weight"`` there is how much the episode counts,
e.g. a word's number of characters, so the handwriting task's mean is the character accuracy).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

__all__ = ["RoundEvaluator"]


class RoundEvaluator:
    """Builds the evaluation env once and scores a policy on it.

    Args:
        source: ``None`` (a fresh copy of the training task, from its spec), an env id, a
            Gymnasium env or a VecEnv.
        env_kwargs: Arguments that override the task's for the default env (held-out folds).
        n_episodes: Episodes per evaluation, or ``"all"``: one pass over an env that walks a
            fixed list of episodes and says how many with ``episodes_per_pass``.
        n_envs: Envs of the default VecEnv (default: up to 4; 1 for ``"all"``).
        seed: Seed of every evaluation's resets.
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

    def _build(self, training_env: VecEnv) -> VecEnv:
        source = self.source
        if isinstance(source, VecEnv):
            return source
        if isinstance(source, gym.Env):
            return DummyVecEnv([lambda: Monitor(source)])
        n_envs = self.n_envs or (
            1 if self.n_episodes == "all" else max(1, min(int(self.n_episodes), 4))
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

    def evaluate(self, policy: Any, training_env: VecEnv) -> dict[str, float]:
        """Run ``policy`` deterministically; returns ``eval_*`` statistics.

        Args:
            policy: Anything with SB3's ``predict``.
            training_env: The training VecEnv (its spec builds the default evaluation env).

        Returns:
            ``eval_mean_reward``, ``eval_std_reward``, ``eval_mean_ep_length`` and one
            ``eval_<metric>`` per task metric.
        """
        if self.env is None:
            self.env = self._build(training_env)
        self.env.seed(self.seed)
        metrics: dict[str, list[tuple[float, float]]] = {}

        def gather(local: dict[str, Any], _: dict[str, Any]) -> None:
            info = local["info"]
            if local["done"] and "task_metrics" in info:
                weight = float(info["task_metrics"].get("weight", 1.0))
                for key, value in info["task_metrics"].items():
                    if key != "weight":
                        metrics.setdefault(key, []).append((float(value), weight))

        n_episodes = self.n_episodes
        if n_episodes == "all":
            n_episodes = int(sum(self.env.get_attr("episodes_per_pass")))
        rewards, lengths = evaluate_policy(
            policy,
            self.env,
            n_eval_episodes=int(n_episodes),
            deterministic=True,
            return_episode_rewards=True,
            callback=gather,
        )
        stats = {
            "eval_mean_reward": float(np.mean(rewards)),
            "eval_std_reward": float(np.std(rewards)),
            "eval_mean_ep_length": float(np.mean(lengths)),
        }
        for key, pairs in metrics.items():
            values, weights = np.asarray(pairs).T
            stats[f"eval_{key}"] = float(np.average(values, weights=weights))
        return stats
