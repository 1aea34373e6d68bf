"""A Ray worker: its share of the training envs, the expert, and a replica of the trainer.

The worker runs the very code a local round runs: a
:class:`~dagger_gym.trainers.collectors.local.RoundCollector` over its envs, calling a replica of
the trainer's own hooks (``_behaviour_actions``, ``_record``), so that DAgger's mixing, SEARN's and
AggreVaTe's rollouts from cloned states, labelling and episode rules are not written twice.
Its envs hold global indices (a slice of the whole training VecEnv): with the per-env draws and
episode numbering of the local collector, env j does in a worker what it does locally.

At each round the driver sends the trainer's state once (the policy with its weights, the
round, beta's schedule...: :func:`trainer_state`); the worker collects its share of the
round's steps and returns a :class:`~dagger_gym.trainers.collectors.ray.shards.Shard`. After the
update, the workers run the round's evaluation episodes too, each a block of them. This module does
not import Ray: the driver wraps :class:`CollectionWorker` as an actor
(:mod:`dagger_gym.trainers.collectors.ray.collector`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecTransposeImage

from dagger_gym.experts import Expert
from dagger_gym.trainers.collectors.local import RoundCollector
from dagger_gym.trainers.collectors.ray.shards import Shard
from dagger_gym.trainers.loop.evaluation import EvaluationEpisodes, RoundEvaluator
from dagger_gym.trainers.loop.protocol import CollectedStep, Rows

__all__ = ["CollectionWorker"]


class CollectionWorker:
    """Builds its envs and the trainer's replica; collects its share of each round.

    Args:
        trainer_class: The trainer's class (its hooks run here).
        state: The driver's trainer's ``replica_state()`` (an allow-list of its attributes).
        make_env: Builds one training env (wrapped as the trainer wraps them).
        expert: The expert (a privileged one runs here, next to its simulator).
        env_indices: The global indices of this worker's envs.
        total_envs: Envs over all workers.
        first_episode: The run's first episode id (the driver's collector's).
        episode_counts: Each env's episode count so far (a restarted worker continues them);
            None for a new run.
        seed: The env seed of global env 0 (env j is reset with ``seed + j``), or None.
        transpose_images: Wrap the envs in ``VecTransposeImage``, as SB3 did the driver's.
    """

    def __init__(
        self,
        trainer_class: type,
        state: dict[str, Any],
        make_env: Callable[[], gym.Env[Any, Any]],
        expert: Expert,
        env_indices: list[int],
        total_envs: int,
        first_episode: int,
        episode_counts: np.ndarray | None,
        seed: int | None,
        transpose_images: bool = False,
    ) -> None:
        import torch

        torch.set_num_threads(1)  # one core per worker: Ray schedules one CPU per actor
        venv: VecEnv = DummyVecEnv([make_env for _ in env_indices])
        if transpose_images:
            venv = VecTransposeImage(venv)
        if seed is not None:
            venv.seed(int(seed) + int(env_indices[0]))
        replica = trainer_class.__new__(trainer_class)  # its hooks, none of its machinery
        replica.__dict__.update(state)
        replica.env = venv
        replica.expert = expert
        self.replica = replica
        self.collector = RoundCollector(
            venv, expert, first_episode, np.asarray(env_indices), total_envs
        )
        self.collector.start(venv.reset(), episode_counts)
        replica.collector = self.collector
        self._evaluators: dict[Any, RoundEvaluator] = {}

    def evaluate(
        self,
        state: dict[str, Any],
        source: str | None,
        env_kwargs: dict[str, Any],
        first: int,
        count: int,
        seed: int,
    ) -> EvaluationEpisodes:
        """Run evaluation episodes ``first .. first + count - 1`` of the learner (not the mixture).

        Episode k is reset with ``seed + k`` as in the driver's
        :class:`~dagger_gym.trainers.loop.evaluation.RoundEvaluator`, so the workers' episodes, put
        end to end, are the driver's.
        """
        self.replica.__dict__.update(state)
        key = (source, tuple(sorted(env_kwargs.items())), first, count, seed)
        if key not in self._evaluators:
            self._evaluators[key] = RoundEvaluator(source, env_kwargs, count, None, seed + first)
        return self._evaluators[key].run_episodes(self.replica.policy, self.collector.env)

    def pid(self) -> int:
        """The worker's process id (the fault tests kill it)."""
        return os.getpid()

    def collect(
        self,
        state: dict[str, Any],
        round_number: int,
        n_steps: int,
        seed: int,
        hooks: tuple[str, str] = ("_behaviour_actions", "_record"),
    ) -> Shard:
        """Collect this worker's share of a round of ``n_steps`` steps over all envs.

        Args:
            state: The driver's trainer's ``replica_state()`` for this round.
            round_number: The round (it seeds the envs' draws).
            n_steps: The round's steps over all envs (each worker keeps its envs' share).
            seed: The run's collection seed.
            hooks: The names of the trainer's methods that act and record (the ones the
                driver's loop passed to its collector), run here on the replica.
        """
        replica, collector = self.replica, self.collector
        replica.__dict__.update(state)
        collector.begin_round(seed, round_number)
        simulated = _simulated_steps(replica)
        act, keep_rows = (getattr(replica, name) for name in hooks)
        step_of_rows: list[np.ndarray] = []
        infos: list[dict[str, Any]] = []
        step = [0]

        def record(obs: Any, labels: np.ndarray, keep: np.ndarray) -> Rows | None:
            rows = keep_rows(obs, labels, keep)
            if rows is not None:
                step_of_rows.append(np.full(len(rows["actions"]), step[0], dtype=np.int64))
            return rows

        def on_step(collected_step: CollectedStep) -> bool:
            step[0] += 1
            infos.extend(
                info["episode"]
                for info, done in zip(collected_step.infos, collected_step.dones, strict=True)
                if done and "episode" in info
            )
            return True

        collected = collector.collect(n_steps, act=act, record=record, on_step=on_step)
        rows = collected.rows
        empty = rows is None
        episodes = np.zeros(0, np.int64) if empty else rows["episodes"]
        env_index = (episodes - collector.first_episode) % collector.total_envs
        return Shard(
            observations=None if empty else rows["observations"],
            actions=np.zeros(0) if empty else rows["actions"],
            episodes=episodes,
            steps=np.zeros(0, np.int64) if empty else rows["steps"],
            weights=None if empty else rows.get("weights"),
            costs=None if empty else rows.get("costs"),
            step_index=np.concatenate(step_of_rows) if step_of_rows else np.zeros(0, np.int64),
            env_index=env_index,
            steps_collected=collected.steps_collected,
            expert_actions_executed=collected.expert_actions_executed,
            episode_counts=collector.episode_counts.copy(),
            episode_infos=infos,
            simulated_steps=_simulated_steps(replica) - simulated,
        )


def _simulated_steps(replica: Any) -> int:
    """Rollout steps the replica has simulated since its worker started (SEARN, AggreVaTe)."""
    rollouts = getattr(replica, "_cost_to_go", None)
    return 0 if rollouts is None else int(rollouts.simulated_steps)
