"""The imitation trainers' round collection and evaluation, through the collector, for SB3.

A mixin of :class:`~dagger_gym.trainers.ImitationAlgorithm`: it builds the round collector
(local, or on Ray), runs one round through it with SB3's step counter, info buffer and
callbacks updated at every vectorised step, and evaluates the learner after the round (in the
Ray workers where the collector evaluates there). The round loop
(:class:`~dagger_gym.trainers.loop.rounds.RoundAlgorithm`) calls ``_collect_round``,
``_round_stats`` and ``_evaluate``; the behaviour and recording hooks it passes to the collector
are :class:`~dagger_gym.trainers.imitation.hooks.RoundHooks`'.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm

from dagger_gym.experts import Expert
from dagger_gym.trainers.collectors.local import RoundCollector
from dagger_gym.trainers.imitation.accounting import LabelBudget
from dagger_gym.trainers.imitation.hooks import RoundHooks
from dagger_gym.trainers.loop.evaluation import RoundEvaluator, evaluation_seed
from dagger_gym.trainers.loop.protocol import CollectedRound, CollectedStep, Collector

__all__ = ["SB3Collection"]


# The SB3 base the mixin runs on, for the type checker only (at run time the trainer has it).
_SB3 = BaseAlgorithm if TYPE_CHECKING else object


class SB3Collection(RoundHooks, _SB3):  # type: ignore[misc, valid-type]
    """Collection and evaluation of a round, on the hooks, for an SB3 ``BaseAlgorithm``."""

    collector: Collector | None  # type: ignore[assignment]
    collector_type: str
    collector_kwargs: dict[str, Any]
    num_workers: int
    envs_per_worker: int
    ray_address: str | None
    steps_per_round: int
    round_ends: str
    eval_env_arg: Any
    eval_env_kwargs: dict[str, Any]
    n_eval_episodes: int | str
    n_eval_envs: int | None
    _collection_seed: int
    _next_episode: int
    _evaluator: RoundEvaluator | None
    _callback: Any
    label_budget: Any

    @property
    def _budget(self) -> LabelBudget | None:
        """The label budget (:class:`LabelBudget`), parsed from ``label_budget``."""
        return LabelBudget.parse(self.label_budget)

    def _optimizers(self) -> list[Any]:
        raise NotImplementedError

    def _make_collector(self, expert: Expert) -> Collector:
        """The round collector: local (:class:`RoundCollector`) or on Ray."""
        if self.collector is not None:
            self.collector.close()  # a new learn(): new workers
        if self.collector_type == "local":
            assert self.env is not None
            return RoundCollector(
                self.env, expert, self._next_episode, on_demand=self.asks_on_demand
            )
        from dagger_gym.trainers.collectors.ray import RayCollector

        return RayCollector(
            self,
            expert,
            self._next_episode,
            num_workers=self.num_workers,
            envs_per_worker=self.envs_per_worker,
            address=self.ray_address,
            seed=self.seed,
            **self.collector_kwargs,
        )

    def _collect_round(self, target: int) -> CollectedRound:
        """Collect one round through the collector; SB3's counters and callbacks per step."""
        assert self.collector is not None and self._callback is not None
        callback = self._callback
        self._update_current_progress_remaining(self.num_timesteps, target)
        self._update_learning_rate(self._optimizers())
        episodes_ended = [0]

        def on_step(step: CollectedStep) -> bool:
            self._observe_step(step)
            self.num_timesteps += step.counted
            episodes_ended[0] += int(np.sum(step.dones))
            new_obs, rewards, dones, infos = step.observations, step.rewards, step.dones, step.infos
            self._update_info_buffer(infos, dones)
            if new_obs is not None:  # None from Ray: the envs are the workers'
                self._last_obs = new_obs
                self._last_episode_starts = dones
            callback.update_locals(locals())
            return bool(callback.on_step())

        callback.on_rollout_start()
        self.collector.begin_round(self._collection_seed, self._round)
        account = self.query_account
        account.start_round()
        collector = self.collector
        budget = self._budget

        def labels_left(recorded: int) -> int:
            if isinstance(collector, RoundCollector):
                ongoing = bool(
                    account.ongoing(collector.episode_ids, collector.episode_steps).any()
                )
                left = account.labels_left(budget, ongoing)
            else:  # on Ray the rows arrive at the round's end: count them here
                left = account.labels_left(budget, False) - recorded
            return int(min(left, 2**62))

        steps = min(self.steps_per_round, target - self.num_timesteps)
        n_envs = self.collector.n_envs

        def lap_per_env(recorded: int, taken: int) -> int:  # or the step cap if it comes first
            return steps if episodes_ended[0] >= n_envs else taken

        progress: Callable[[int, int], int] | None = None
        if self.ends_rounds_itself:
            progress = self._round_progress
        elif self.round_ends == "episode":
            progress = lap_per_env
        collected = self.collector.collect(
            steps,
            act=self._behaviour_actions,
            record=self._record,
            on_step=on_step,
            progress=progress,
            budget_left=lambda: target - self.num_timesteps,
            after_step=self._after_step,
            labels_left=None if budget is None else labels_left,
        )
        if not isinstance(collector, RoundCollector) and collected.rows is not None:
            account.add_rows(collected.rows["episodes"], collected.rows["steps"])

        self._next_episode = self.collector.next_episode
        callback.on_rollout_end()
        return collected

    def _budget_exhausted(self) -> bool:
        budget = self._budget
        if budget is None or budget.per != "run":
            return False
        spent = self.query_account.labels_left(budget, False) <= 0
        if spent and self.verbose >= 1:
            account = self.query_account
            print(
                f"The label budget is spent ({account.labels_total} labels, "
                f"{account.interventions_total} interventions): learn stops."
            )
        return spent

    def _round_stats(self, collected: CollectedRound) -> dict[str, float]:
        assert self.dataset is not None
        stats: dict[str, float] = {"expert_labels": len(self.dataset)}
        stats.update(self.query_account.round_stats())
        if collected.steps_collected:  # not for BC.fit's rounds, which collect nothing
            stats["expert_action_fraction"] = (
                collected.expert_actions_executed / collected.steps_collected
            )
        return stats

    def _evaluate(self) -> dict[str, float] | None:
        """Evaluate the learner (not the mixture); on Ray, in the workers."""
        if self.n_eval_episodes == 0:
            return None
        if self._evaluator is None:
            self._evaluator = RoundEvaluator(
                self.eval_env_arg,
                self.eval_env_kwargs,
                self.n_eval_episodes,
                self.n_eval_envs,
                evaluation_seed(self.seed),
            )
        assert self.env is not None
        if self.collector is not None and self.collector.evaluates_remotely:
            stats = self.collector.evaluate(self._evaluator)
            if stats is not None:
                return stats
        return self._evaluator.evaluate(self.policy, self.env)
