"""The base of the imitation trainers: the round loop on SB3's ``BaseAlgorithm``.

A round is Algorithm 4.1's loop body, run by :class:`~dagger_gym.trainers.loop.rounds.
RoundAlgorithm` (the loop every reduction shares); this file supplies the imitation pieces:

1. collect: run the round's behaviour policy (for DAgger the mixture
   beta_i pi* + (1 - beta_i) pi_hat_i, drawn per env and per step) for ``steps_per_round``
   environment steps through the collector (:mod:`~dagger_gym.trainers.collectors`), which
   returns every visited observation with the expert's label; the loop aggregates them,
   D <- D U D_i;
2. update: score the current policy on D_i (the *online loss* of the round), let the no-regret
   learner choose pi_hat_(i+1), and measure how much the loss on D_i moved (online stability,
   §4.4);
3. evaluate the learner itself (not the mixture); the loop keeps the best round's policy
   ("return best pi_hat_i on validation"), logs, and checkpoints the dataset and the model.

The hooks a trainer may override live in :mod:`~dagger_gym.trainers.imitation.hooks`, the
round's collection and evaluation through the collector (SB3's counters and callbacks) in
:mod:`~dagger_gym.trainers.imitation.collection`
(docs/architecture.md lists them with the data flow); env and expert preparation in
:mod:`~dagger_gym.trainers.imitation.training_env`, evaluation in
:mod:`~dagger_gym.trainers.loop.evaluation`, files in :mod:`~dagger_gym.trainers.imitation.files`
and :mod:`~dagger_gym.trainers.files.serialization`.
"""

from __future__ import annotations

import copy
import os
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
from dagger_gym.trainers.collectors.ray.collector import check_collector_kwargs
from dagger_gym.trainers.files.serialization import SafeSerialization
from dagger_gym.trainers.imitation.arguments import (
    check_collector,
    check_eval_episodes,
    check_label_budget,
    check_n_envs,
    check_round_ends,
    check_round_size,
    policy_from_name,
    renamed_arguments,
    round_only_defaults,
)
from dagger_gym.trainers.imitation.collection import SB3Collection
from dagger_gym.trainers.imitation.files import ImitationFiles
from dagger_gym.trainers.imitation.hedge_mixture import use_fixed_mixture
from dagger_gym.trainers.imitation.regret import online_update
from dagger_gym.trainers.imitation.training_env import prepare_training_env, resolve_expert
from dagger_gym.trainers.loop.evaluation import RoundEvaluator
from dagger_gym.trainers.loop.protocol import Collector, select_rows
from dagger_gym.trainers.loop.rounds import RoundAlgorithm, check_budget
from dagger_gym.trainers.loop.seeds import collection_seed

__all__ = ["ImitationAlgorithm", "round_only_defaults", "select_rows"]

# round_only_defaults and select_rows are re-exported for the trainers built on this base.

SelfImitation = TypeVar("SelfImitation", bound="ImitationAlgorithm")

_SUPPORTED_ACTION_SPACES = (
    gym.spaces.Discrete,
    gym.spaces.Box,
    gym.spaces.MultiDiscrete,
    gym.spaces.MultiBinary,
)


class ImitationAlgorithm(
    SB3Collection, ImitationFiles, SafeSerialization, RoundAlgorithm, BaseAlgorithm
):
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
            ``envs_per_worker`` envs each and the expert (:mod:`dagger_gym.trainers.collectors.ray`;
            the ``[ray]`` extra). With a seed, a Ray run's dataset equals a local run's with as
            many envs. The envs are built from the training env's spec (pass an id); the
            driver keeps one env for the spaces, and evaluates in this process.
        num_workers: Ray actors (``collector="ray"``; default 2). Refused with the local
            collector, which has ``n_envs`` envs in this process.
        envs_per_worker: Envs per actor (default ``n_envs / num_workers``, 1 if ``n_envs``
            is 1): the run has ``num_workers * envs_per_worker`` envs.
        ray_address: The Ray cluster to attach to (``"auto"``: the one ``ray start`` runs;
            None: Ray already initialised here, or a new local one).
        label_budget: How much the expert may be asked
            (:class:`~dagger_gym.trainers.imitation.accounting.LabelBudget`): an int (labels
            in the run), ``"labels:N"`` or ``"interventions:N"`` with an optional ``"/round"``,
            or ``{"labels": N, "interventions": M, "per": "run" | "round"}``. The expert is
            never asked past it; a spent budget ends the round (per round) or the run (the
            round in progress is finished and evaluated). Default: no budget.
        collector_kwargs: More arguments of
        :class:`~dagger_gym.trainers.collectors.ray.RayCollector`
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
    _callback: BaseCallback | None = None
    """The SB3 callback of the ``learn`` call in progress."""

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
        num_workers: int | None = None,
        envs_per_worker: int | None = None,
        ray_address: str | None = None,
        collector_kwargs: dict[str, Any] | None = None,
        label_budget: int | str | dict[str, Any] | None = None,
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
        self._init_rounds(return_best, checkpoint_dir)
        check_eval_episodes(n_eval_episodes, eval_env if eval_env is not None else env)
        self.num_workers, self.envs_per_worker = check_collector(
            type(self), collector, self.n_envs, num_workers, envs_per_worker, round_ends
        )
        self.collector_type = collector
        self.label_budget = check_label_budget(label_budget, collector)
        self.ray_address = ray_address
        self.collector_kwargs = dict(collector_kwargs or {})
        check_collector_kwargs(self.collector_kwargs)  # a typo named now, not at learn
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
        self.deterministic_collection = deterministic_collection
        self.dataset: AggregatedDataset | None = None
        self.learner: OnlineLearner | None = None
        self.collector: Collector | None = None
        self._next_episode = 0
        self._online_losses: list[float] = []
        if _init_setup_model:
            self._setup_model()

    def _get_policy_from_name(self, policy_name: str) -> type[BasePolicy]:
        return policy_from_name(type(self), self.policy_aliases, policy_name)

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
                False stops training at once (the labels collected so far stay in D).
            log_interval: Rounds between logger dumps.
            tb_log_name: TensorBoard run name.
            reset_num_timesteps: Whether to restart the step counter.
            progress_bar: Show a progress bar (tqdm + rich).

        Returns:
            self.
        """
        total_timesteps = check_budget(total_timesteps)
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
        self._callback = callback
        try:
            self._run_rounds(total_timesteps, log_interval)
        finally:
            self._callback = None
        callback.on_training_end()
        return self

    def _update(self, new_indices: np.ndarray) -> dict[str, float]:
        return self._update_policy(new_indices)

    def _update_policy(self, new_indices: np.ndarray) -> dict[str, float]:
        """Score pi_hat_i on D_i (online loss), let the learner choose pi_hat_(i+1).

        Logs the online loss, the online stability (§4.4) and the regret estimate
        (:func:`~dagger_gym.trainers.imitation.regret.online_update`).
        """
        assert self.dataset is not None and self.learner is not None
        self._attach_learner()
        return online_update(
            self.learner, self.dataset, new_indices, self._round, self._online_losses
        )

    @property
    def best_mean_reward(self) -> float:
        """The best round's mean evaluation reward (-inf before the first evaluated round)."""
        return self.best.score

    def set_env(self, env: GymEnv | str, force_reset: bool = True) -> None:
        """Set a new training env (ids and plain envs are wrapped to label themselves)."""
        venv, resolved = prepare_training_env(env, self.expert, self.wrap_training_env)
        if resolved is not None:
            self.expert = resolved
        super().set_env(venv, force_reset)  # type: ignore[arg-type]
        self.collector = None

    @classmethod
    def resume(  # type: ignore[override]
        cls: type[SelfImitation],
        folder: str | os.PathLike[str],
        env: GymEnv | str | None = None,
        expert: Expert | Any = None,
        **kwargs: Any,
    ) -> SelfImitation:
        """Continue a run from its ``checkpoint_dir`` (:meth:`RoundAlgorithm.resume`).

        Args:
            folder: The folder given as ``checkpoint_dir`` to the run.
            env: The training env or its id (the model's saved env is not restored).
            expert: The expert (experts are not saved with a model).
            **kwargs: Passed to :meth:`load` (``checkpoint_dir=`` redirects later rounds).

        Returns:
            The trainer; call ``learn(..., reset_num_timesteps=False)`` to go on.
        """
        return super().resume(folder, env, expert=expert, **kwargs)
