"""The base every dagger-gym trainer shares: an SB3 ``BaseAlgorithm`` that runs rounds.

This file is the round of Algorithm 4.1 (DESIGN §3); the machinery lives beside it:
collection in :mod:`~dagger_gym.trainers.collection` (the step loop, labels, episodes),
env and expert preparation in :mod:`~dagger_gym.trainers.training_env`, evaluation in
:mod:`~dagger_gym.trainers.evaluation`, checkpoints in :mod:`~dagger_gym.trainers.checkpoint`,
saving and loading without pickle in :mod:`~dagger_gym.trainers.serialization`. A round:

1. run the round's behaviour policy (for DAgger the mixture beta_i pi* + (1 - beta_i) pi_hat_i,
   drawn per env and per step) for ``steps_per_round`` environment steps, labelling every visited
   observation with the expert and aggregating: D <- D U D_i;
2. score the current policy on D_i (the *online loss* of the round), let the no-regret learner
   choose pi_hat_(i+1), and measure how much the loss on D_i moved (online stability, §4.4);
3. evaluate the learner itself (not the mixture) and keep the best round's policy
   ("return best pi_hat_i on validation");
4. log, and write the dataset and the model so that a crash loses at most this round.

The hooks a trainer may override (docs/architecture.md lists them with the data flow):
:meth:`_behaviour_actions` (who acts), :meth:`_record` (what enters D), :meth:`_update_policy`
(how the policy is updated), :meth:`_trained_module` (which module and optimizer the learner
trains this round), :meth:`_loss_fn`, :meth:`_make_dataset`, :meth:`wrap_training_env`,
:meth:`_round_progress`, :meth:`_after_step` and :meth:`_finished`.
"""

from __future__ import annotations

import copy
import os
import time
from collections.abc import Callable
from typing import Any, ClassVar, TypeVar

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import (
    ActorCriticCnnPolicy,
    ActorCriticPolicy,
    BasePolicy,
    MultiInputActorCriticPolicy,
)
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback

from dagger_gym.data import AggregatedDataset
from dagger_gym.experts import Expert
from dagger_gym.learners import OnlineLearner, make_learner
from dagger_gym.learners.hedge import Hedge
from dagger_gym.policies import LinearPolicy, is_composite
from dagger_gym.trainers.arguments import (
    check_collector,
    check_eval_episodes,
    check_n_envs,
    check_round_ends,
    check_round_size,
    renamed_arguments,
    round_only_defaults,
)
from dagger_gym.trainers.checkpoint import Checkpoints, check_checkpoint_dir, write_checkpoint
from dagger_gym.trainers.collection import CollectedStep, RoundCollector, select_rows
from dagger_gym.trainers.draws import collection_seed
from dagger_gym.trainers.evaluation import RoundEvaluator
from dagger_gym.trainers.hedge_mixture import use_fixed_mixture
from dagger_gym.trainers.hooks import RoundHooks
from dagger_gym.trainers.regret import online_update
from dagger_gym.trainers.round_log import log_round
from dagger_gym.trainers.serialization import SafeSerialization
from dagger_gym.trainers.training_env import prepare_training_env, resolve_expert

__all__ = ["ImitationAlgorithm", "round_only_defaults", "select_rows"]

# round_only_defaults and select_rows are re-exported for the trainers built on this base.

SelfImitation = TypeVar("SelfImitation", bound="ImitationAlgorithm")

_SUPPORTED_ACTION_SPACES = (
    gym.spaces.Discrete,
    gym.spaces.Box,
    gym.spaces.MultiDiscrete,
    gym.spaces.MultiBinary,
)


class ImitationAlgorithm(RoundHooks, Checkpoints, SafeSerialization, BaseAlgorithm):
    """Interactive imitation learning as rounds of no-regret online learning.

    Args:
        policy: ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"`` or an SB3 policy class.
        env: An env id, a Gymnasium env or an SB3 ``VecEnv``. Envs built here (from an id) and
            plain envs are wrapped in :class:`~dagger_gym.wrappers.QueryExpert`, so that labels
            are computed inside the env's process; a ``VecEnv`` whose envs are not wrapped is
            labelled in this process (observation experts) or through
            ``env_method("expert_action")`` (the env's own expert).
        expert: The expert pi*: an :class:`~dagger_gym.experts.Expert`, an SB3 model, a
            callable on a batch of observations, or ``"env"``. Default: the expert the library
            ships for the task (:func:`~dagger_gym.experts.expert_for`).
        steps_per_round: Environment steps collected per round (over all envs), like PPO's
            ``n_steps * n_envs``. With several envs the round's last vectorised step keeps
            only the rows needed, so that a round adds exactly this many samples.
        round_ends: ``"steps"`` (a round is ``steps_per_round`` steps) or ``"episode"`` (a
            round ends once as many episodes have ended in it as there are envs, e.g. one lap
            of the kart per round as in the reference's Figure 7; ``steps_per_round`` caps it).
        learner: The online learner (:mod:`dagger_gym.learners`) or its name; default
            warm-started Follow-the-Leader.
        learner_kwargs: Constructor arguments of a learner given by name.
        learning_rate: Learning rate of the policy's optimizer (a float or an SB3 schedule).
        n_envs: Number of envs when ``env`` is an id.
        eval_env: Where the learner is evaluated after each round; default: a fresh copy of the
            training task (``eval_env_kwargs`` override its arguments, e.g. held-out folds).
        eval_env_kwargs: Keyword arguments for the default evaluation env.
        n_eval_episodes: Evaluation episodes per round (0 disables evaluation, and then the last
            policy is returned). ``"all"``: one pass over an evaluation env that walks through a
            fixed list of episodes (it tells how many with ``episodes_per_pass``, as the
            handwriting env does for its test words).
        n_eval_envs: Envs of the default evaluation VecEnv (default: one per episode, at most
            64, stepped together; 1 for ``"all"``). Scores do not depend on it: episode k is
            always reset with ``seed + k``.
        return_best: Keep the policy of the best evaluated round at the end of ``learn``
            (Algorithm 4.1's "return best pi_hat_i on validation"); False keeps the last.
        deterministic_collection: Whether the learner acts with its deterministic action while
            collecting (the policy that will be deployed) or samples from its distribution.
        checkpoint_dir: If set, the dataset and the model are written there at the end of every
            round (``dataset.npz``, ``model.zip``), so that :meth:`resume` loses at most the
            round in progress. Must not be a file.
        policy_kwargs: Keyword arguments of the policy.
        tensorboard_log: TensorBoard log folder.
        verbose: 0 silent, 1 round summaries.
        collector: ``"local"`` (the training VecEnv, in this process or SB3's subprocesses)
            or ``"ray"``: each round is collected by ``num_workers`` Ray actors holding
            ``envs_per_worker`` envs each and the expert (:mod:`dagger_gym.distributed`; the
            ``[ray]`` extra). With a seed, a Ray run's dataset equals a local run's with as
            many envs. The envs are built from the training env's spec (pass an id); the
            driver keeps one env for the spaces, and evaluates in this process.
        num_workers: Ray actors (``collector="ray"``).
        envs_per_worker: Envs per actor (default ``n_envs / num_workers``, 1 if ``n_envs``
            is 1): the run has ``num_workers * envs_per_worker`` envs.
        ray_address: The Ray cluster to attach to (``"auto"``: the one ``ray start`` runs;
            None: Ray already initialised here, or a new local one).
        collector_kwargs: More arguments of :class:`~dagger_gym.distributed.RayCollector`
            (``max_restarts``, ``timeout``, ``num_cpus``).
        seed: Seed of everything: policy initialisation, mixing draws, minibatches, envs.
        device: Torch device.
        _init_setup_model: Build the policy now (SB3's convention; ``load`` passes False).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": ActorCriticPolicy,
        "CnnPolicy": ActorCriticCnnPolicy,
        "MultiInputPolicy": MultiInputActorCriticPolicy,
        "LinearPolicy": LinearPolicy,
    }
    log_prefix: ClassVar[str] = "dagger"
    """Namespace of the round metrics in the logger (``dagger/round``, ...)."""

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: GymEnv | str | None,
        expert: Expert | Any = None,
        steps_per_round: int = 1000,
        round_ends: str = "steps",
        learner: OnlineLearner | str | None = None,
        learner_kwargs: dict[str, Any] | None = None,
        learning_rate: float | Callable[[float], float] = 1e-3,
        n_envs: int = 1,
        eval_env: GymEnv | str | None = None,
        eval_env_kwargs: dict[str, Any] | None = None,
        n_eval_episodes: int | str = 10,
        n_eval_envs: int | None = None,
        return_best: bool = True,
        deterministic_collection: bool = True,
        checkpoint_dir: str | os.PathLike[str] | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        collector: str = "local",
        num_workers: int = 2,
        envs_per_worker: int | None = None,
        ray_address: str | None = None,
        collector_kwargs: dict[str, Any] | None = None,
        seed: int | None = None,
        device: torch.device | str = "auto",
        _init_setup_model: bool = True,
        **renamed: Any,
    ) -> None:
        moved = renamed_arguments(type(self), renamed)
        steps_per_round = moved.get("steps_per_round", steps_per_round)
        deterministic_collection = moved.get("deterministic_collection", deterministic_collection)
        self.steps_per_round = check_round_size(steps_per_round)
        self.round_ends = check_round_ends(round_ends)
        self.n_envs = check_n_envs(n_envs, env)
        self.checkpoint_dir = check_checkpoint_dir(checkpoint_dir)
        check_eval_episodes(n_eval_episodes, eval_env if eval_env is not None else env)
        self.num_workers, self.envs_per_worker = check_collector(
            type(self), collector, self.n_envs, num_workers, envs_per_worker, round_ends
        )
        self.collector_type = collector
        self.ray_address = ray_address
        self.collector_kwargs = dict(collector_kwargs or {})
        driver_envs = 1 if collector == "ray" else n_envs  # the workers hold the real ones
        self.expert = expert
        if _init_setup_model:
            env, resolved = prepare_training_env(env, expert, self.wrap_training_env, driver_envs)
            self.expert = resolved if resolved is not None else expert
        super().__init__(
            policy=policy,
            env=env,  # type: ignore[arg-type]
            learning_rate=learning_rate,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=True,
            seed=seed,
            supported_action_spaces=_SUPPORTED_ACTION_SPACES,
        )
        self._learner_arg = learner
        self.learner_kwargs = dict(learner_kwargs or {})
        self.eval_env_arg = eval_env
        self.eval_env_kwargs = dict(eval_env_kwargs or {})
        self.n_eval_episodes = n_eval_episodes
        self.n_eval_envs = n_eval_envs
        self.return_best = return_best
        self.deterministic_collection = deterministic_collection
        self.dataset: AggregatedDataset | None = None
        self.learner: OnlineLearner | None = None
        self.collector: RoundCollector | None = None
        self._round = 0
        self._next_episode = 0
        self._online_losses: list[float] = []
        self.round_history: list[dict[str, float]] = []
        self.best_round = 0
        self.best_mean_reward = -np.inf
        self._best_state: dict[str, Any] | None = None
        if _init_setup_model:
            self._setup_model()

    def _resolve_expert(self) -> Expert:
        """The expert as an :class:`Expert`, checked against the training env."""
        if self.env is None:
            raise ValueError(
                f"{type(self).__name__} has no env to collect from (it was loaded without "
                f"one): pass env= to {type(self).__name__}.load(path, env=...) or resume(...), "
                "or call set_env(env)."
            )
        if not isinstance(self.expert, Expert):
            self.expert = resolve_expert(self.expert, self.env)
        return self.expert

    # ------------------------------------------------------------------ setup
    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self.policy = self.policy_class(  # type: ignore[assignment]
            self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs
        ).to(self.device)
        self.learner = make_learner(copy.deepcopy(self._learner_arg), **self.learner_kwargs)
        if isinstance(self.learner, Hedge):
            use_fixed_mixture(self, self.learner)
        self._attached: torch.nn.Module | None = None
        if self.dataset is None:
            self.dataset = self._make_dataset()
        if getattr(self, "_collection_seed", None) is None:  # a loaded model keeps its streams
            self._collection_seed = collection_seed(self.seed)
        self._evaluator: RoundEvaluator | None = None

    def _attach_learner(self) -> torch.nn.Module:
        """Point the learner at :meth:`_trained_module`'s module.

        Only when the module changes: a learner's state (FTRL's anchor, the minibatch RNG)
        lives across rounds.
        """
        assert self.learner is not None
        module, optimizer = self._trained_module()
        if module is not self._attached:
            self.learner.setup(
                module, optimizer, self.device, seed=self.seed, loss_fn=self._loss_fn()
            )
            self._attached = module
        return module

    def _optimizers(self) -> list[torch.optim.Optimizer]:
        """Optimizers whose learning rate follows ``learning_rate`` (SB3's schedule)."""
        return [] if is_composite(self.policy) else [self.policy.optimizer]

    # ------------------------------------------------------------------ the round loop
    def learn(
        self: SelfImitation,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str = "run",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfImitation:
        """Run rounds until ``total_timesteps`` environment steps have been collected.

        The round counter, the beta schedule and the aggregated dataset are the algorithm's
        state and carry over between calls (like a replay buffer in SB3);
        ``reset_num_timesteps`` only restarts the step counter, as in SB3. After
        :meth:`load` (or :meth:`resume`), ``learn(..., reset_num_timesteps=False)`` continues
        the run where it stopped.

        Args:
            total_timesteps: Environment steps to collect (expert labels, for trainers that
                label every step): exactly this many, with any number of envs.
            callback: SB3 callback(s), called after every vectorised env step; one returning
                False stops training at once.
            log_interval: Rounds between logger dumps.
            tb_log_name: TensorBoard run name.
            reset_num_timesteps: Whether to restart the step counter.
            progress_bar: Show a progress bar (tqdm + rich).

        Returns:
            self.
        """
        if isinstance(total_timesteps, float) and total_timesteps.is_integer():
            total_timesteps = int(total_timesteps)  # learn(1e5), as SB3 users write it
        if isinstance(total_timesteps, bool) or not isinstance(total_timesteps, int | np.integer):
            raise TypeError(f"total_timesteps must be an integer, got {total_timesteps!r}.")
        if total_timesteps < 1:
            raise ValueError(f"total_timesteps must be at least 1, got {total_timesteps}.")
        expert = self._resolve_expert()
        sb3_resets = reset_num_timesteps or self._last_obs is None
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        if self.collector is None or sb3_resets or not self.collector.started:
            if not sb3_resets:
                self._last_obs = self.env.reset()  # type: ignore[union-attr, assignment]
            self.collector = self._make_collector(expert)
            self.collector.start(self._last_obs)
        self._before_learn(total_timesteps)
        callback.on_training_start(locals(), globals())
        keep_going = True
        while keep_going and self.num_timesteps < total_timesteps and not self._finished():
            keep_going = self._run_round(callback, total_timesteps, log_interval)
        callback.on_training_end()
        if self.return_best and self._best_state is not None:
            self._restore_policy(self._best_state)
        return self

    def _make_collector(self, expert: Expert) -> Any:
        """The round collector: local (:class:`RoundCollector`) or on Ray."""
        if getattr(self.collector, "close", None) is not None:
            self.collector.close()  # type: ignore[union-attr]  # a new learn(): new workers
        if self.collector_type == "local":
            return RoundCollector(self.env, expert, self._next_episode)  # type: ignore[arg-type]
        from dagger_gym.distributed import RayCollector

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

    def _run_round(self, callback: BaseCallback, total_timesteps: int, log_interval: int) -> bool:
        assert self.dataset is not None and self.collector is not None
        self._round += 1
        self._update_current_progress_remaining(self.num_timesteps, total_timesteps)
        self._update_learning_rate(self._optimizers())
        start = len(self.dataset)
        collector = self.collector
        executed_before, collected_before = (
            collector.expert_actions_executed,
            collector.steps_collected,
        )
        tic = time.perf_counter()
        completed = self._collect_round(callback, total_timesteps)
        collect_time = time.perf_counter() - tic
        self._next_episode = collector.next_episode
        new_indices = np.arange(start, len(self.dataset))
        if not completed or len(new_indices) == 0:
            return False  # stopped by a callback, or the budget ran out before any label
        tic = time.perf_counter()
        round_stats = self._update_policy(new_indices)
        update_time = time.perf_counter() - tic
        tic = time.perf_counter()
        round_stats.update(self._evaluate_round())
        eval_time = time.perf_counter() - tic
        executed = collector.expert_actions_executed - executed_before
        collected = max(collector.steps_collected - collected_before, 1)
        round_stats.update(
            {
                "round": self._round,
                "expert_labels": len(self.dataset),
                "expert_action_fraction": executed / collected,
                "collect_time": collect_time,
                "update_time": update_time,
                "eval_time": eval_time,
                "timesteps": self.num_timesteps,
            }
        )
        self.round_history.append(round_stats)
        log_round(self, round_stats, log_interval)
        if self.checkpoint_dir is not None:
            write_checkpoint(self, self.checkpoint_dir)
        return True

    def _collect_round(self, callback: BaseCallback, total_timesteps: int) -> bool:
        """Collect one round through the collector; SB3's counters and callbacks per step."""
        assert self.collector is not None and self.dataset is not None
        start = len(self.dataset)

        episodes_ended = [0]

        def on_step(step: CollectedStep) -> bool:
            self.num_timesteps += step.counted
            episodes_ended[0] += int(np.sum(step.dones))
            new_obs, rewards, dones, infos = step.observations, step.rewards, step.dones, step.infos
            self._update_info_buffer(infos, dones)
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones
            callback.update_locals(locals())
            return bool(callback.on_step())

        callback.on_rollout_start()
        self.collector.begin_round(self._collection_seed, self._round)
        steps = min(self.steps_per_round, total_timesteps - self.num_timesteps)
        progress = None
        if type(self)._round_progress is not ImitationAlgorithm._round_progress:
            progress = lambda taken: self._round_progress(start, taken)  # noqa: E731
        elif self.round_ends == "episode":  # a lap per env, or the step cap if it comes first
            n_envs = self.collector.n_envs
            progress = lambda taken: steps if episodes_ended[0] >= n_envs else taken  # noqa: E731
        completed = self.collector.collect(
            steps,
            act=self._behaviour_actions,
            record=self._record,
            on_step=on_step,
            progress=progress,
            budget_left=lambda: total_timesteps - self.num_timesteps,
            after_step=self._after_step,
        )
        callback.on_rollout_end()
        return completed

    def _update_policy(self, new_indices: np.ndarray) -> dict[str, float]:
        """Score pi_hat_i on D_i (online loss), let the learner choose pi_hat_(i+1).

        Logs the online loss, the online stability (§4.4) and the regret estimate
        (:func:`~dagger_gym.trainers.regret.online_update`).
        """
        assert self.dataset is not None and self.learner is not None
        self._attach_learner()
        return online_update(
            self.learner, self.dataset, new_indices, self._round, self._online_losses
        )

    # ------------------------------------------------------------------ evaluation
    def _evaluate_round(self) -> dict[str, float]:
        """Evaluate the learner (not the mixture) and keep the best round's policy."""
        if self.n_eval_episodes == 0:
            self._best_state = None
            return {}
        if self._evaluator is None:
            seed = 10_000 + (self.seed if self.seed is not None else 0)
            self._evaluator = RoundEvaluator(
                self.eval_env_arg,
                self.eval_env_kwargs,
                self.n_eval_episodes,
                self.n_eval_envs,
                seed,
            )
        assert self.env is not None
        remote = getattr(self.collector, "evaluate", None)  # Ray: in the workers
        stats = remote(self._evaluator) if remote is not None else None
        if stats is None:
            stats = self._evaluator.evaluate(self.policy, self.env)
        if stats["eval_mean_reward"] > self.best_mean_reward or self._best_state is None:
            self.best_mean_reward = stats["eval_mean_reward"]
            self.best_round = self._round
            self._best_state = self._snapshot_policy()
        return stats

    def set_env(self, env: GymEnv | str, force_reset: bool = True) -> None:
        """Set a new training env (ids and plain envs are wrapped to label themselves)."""
        venv, resolved = prepare_training_env(env, self.expert, self.wrap_training_env)
        if resolved is not None:
            self.expert = resolved
        super().set_env(venv, force_reset)  # type: ignore[arg-type]
        self.collector = None
