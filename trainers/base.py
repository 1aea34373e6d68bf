"""The base every dagger-gym trainer shares: an SB3 ``BaseAlgorithm`` that runs rounds.

A round of the reductions (reference Algorithm 4.1; DESIGN §3):

1. run the round's behaviour policy (for DAgger the mixture beta_i pi* + (1 - beta_i) pi_hat_i,
   drawn per env and per step) for ``rollout_steps`` environment steps;
2. label every visited observation with the expert and aggregate: D <- D U D_i;
3. score the current policy on D_i (the *online loss* of the round), then let the no-regret
   learner choose pi_hat_(i+1);
4. evaluate the learner itself (not the mixture) on an evaluation env and keep the best round's
   policy ("return best pi_hat_i on validation");
5. log, and write the dataset (and the model) so that a crash loses at most this round.

A concrete trainer overrides only :meth:`_behaviour_actions` (who acts during collection) and,
where its algorithm needs it, :meth:`_update_policy`.
"""

from __future__ import annotations

import copy
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.policies import (
    ActorCriticCnnPolicy,
    ActorCriticPolicy,
    BasePolicy,
    MultiInputActorCriticPolicy,
)
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback
from stable_baselines3.common.vec_env import DummyVecEnv

from dagger_gym.data import AggregatedDataset
from dagger_gym.experts import Expert, as_expert, check_action_space, expert_for
from dagger_gym.learners import OnlineLearner, make_learner
from dagger_gym.policies import LinearPolicy
from dagger_gym.trainers.evaluation import RoundEvaluator
from dagger_gym.trainers.labels import ExpertLabeller
from dagger_gym.wrappers import QueryExpert

__all__ = ["ImitationAlgorithm", "fit_each_round", "select_rows"]

SelfImitation = TypeVar("SelfImitation", bound="ImitationAlgorithm")

_SUPPORTED_ACTION_SPACES = (
    gym.spaces.Discrete,
    gym.spaces.Box,
    gym.spaces.MultiDiscrete,
    gym.spaces.MultiBinary,
)


def select_rows(obs: Any, mask: np.ndarray) -> Any:
    """The rows of a (possibly Dict) observation batch where ``mask`` holds."""
    if isinstance(obs, dict):
        return {key: value[mask] for key, value in obs.items()}
    return obs[mask]


def fit_each_round(kwargs: dict[str, Any]) -> dict[str, Any]:
    """Defaults of the trainers that fit a fresh policy on each round's data only.

    SMILe, SEARN and forward training train the round's new policy on D_n alone and return
    their final (mixture or non-stationary) policy: their learner defaults to gradient steps
    on the new round (``"ogd"`` without step-size decay) and ``return_best`` to False.
    """
    kwargs = dict(kwargs)
    kwargs.setdefault("return_best", False)
    if kwargs.get("learner") in (None, "ogd"):
        kwargs["learner"] = "ogd"
        kwargs["learner_kwargs"] = {"decay": False, **(kwargs.get("learner_kwargs") or {})}
    return kwargs


class ImitationAlgorithm(BaseAlgorithm):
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
        rollout_steps: Environment steps collected per round (over all envs), like PPO's
            ``n_steps * n_envs``.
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
        n_eval_envs: Envs of the default evaluation VecEnv (default: up to 4). Use 1 for an env
            that walks through a fixed list of episodes (the handwriting test words).
        return_best: Keep the policy of the best evaluated round at the end of ``learn``
            (Algorithm 4.1's "return best pi_hat_i on validation"); False keeps the last.
        deterministic_rollouts: Whether the learner acts with its deterministic action while
            collecting (the policy that will be deployed) or samples from its distribution.
        checkpoint_dir: If set, the dataset and the model are written there at the end of every
            round (``dataset.npz``, ``model.zip``), so that :meth:`resume` loses at most the
            round in progress.
        policy_kwargs: Keyword arguments of the policy.
        tensorboard_log: TensorBoard log folder.
        verbose: 0 silent, 1 round summaries.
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
        rollout_steps: int = 1000,
        learner: OnlineLearner | str | None = None,
        learner_kwargs: dict[str, Any] | None = None,
        learning_rate: float | Callable[[float], float] = 1e-3,
        n_envs: int = 1,
        eval_env: GymEnv | str | None = None,
        eval_env_kwargs: dict[str, Any] | None = None,
        n_eval_episodes: int | str = 10,
        n_eval_envs: int | None = None,
        return_best: bool = True,
        deterministic_rollouts: bool = True,
        checkpoint_dir: str | os.PathLike[str] | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: torch.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        if isinstance(rollout_steps, bool) or not isinstance(rollout_steps, int | np.integer):
            raise TypeError(f"rollout_steps must be an integer, got {rollout_steps!r}.")
        if rollout_steps < 1:
            raise ValueError(
                f"rollout_steps (the round size) must be at least 1, got {rollout_steps}: a round "
                "has to collect data. Use e.g. rollout_steps=1000."
            )
        if n_eval_episodes != "all" and (
            not isinstance(n_eval_episodes, int | np.integer) or n_eval_episodes < 0
        ):
            raise ValueError(
                f"n_eval_episodes must be a number >= 0 or 'all', got {n_eval_episodes!r}."
            )
        self.expert = expert
        self.rollout_steps = int(rollout_steps)
        if _init_setup_model:
            env = self._prepare_env(env, expert, n_envs)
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
        self.deterministic_rollouts = deterministic_rollouts
        self.checkpoint_dir = None if checkpoint_dir is None else str(checkpoint_dir)
        self.dataset: AggregatedDataset | None = None
        self.learner: OnlineLearner | None = None
        self._round = 0
        self._next_episode = 0
        self._online_losses: list[float] = []
        self.round_history: list[dict[str, float]] = []
        self.best_round = 0
        self.best_mean_reward = -np.inf
        self._best_state: dict[str, Any] | None = None
        self._expert_actions_executed = 0
        self._steps_collected = 0
        self._labels: np.ndarray | None = None
        self._labeller: ExpertLabeller | None = None
        if _init_setup_model:
            self._setup_model()

    # ------------------------------------------------------------------ env and expert
    def _prepare_env(self, env: GymEnv | str | None, expert: Any, n_envs: int) -> GymEnv | None:
        """Build envs from an id and wrap plain envs so that they label themselves."""
        if isinstance(env, str):
            expert_obj = self._resolve_expert_for_id(env, expert)
            self.expert = expert_obj
            return make_vec_env(
                env,
                n_envs=n_envs,
                wrapper_class=self.wrap_training_env,
                wrapper_kwargs={"expert": expert_obj},
            )
        if isinstance(env, gym.Env):
            from stable_baselines3.common.env_util import is_wrapped

            if is_wrapped(env, QueryExpert):
                return env
            expert_obj = self._resolve_expert_for_env(env, expert)
            self.expert = expert_obj
            if not is_wrapped(env, Monitor):
                env = Monitor(env)
            return DummyVecEnv([lambda: self.wrap_training_env(env, expert_obj)])
        return env

    @classmethod
    def wrap_training_env(cls, env: gym.Env[Any, Any], expert: Expert) -> gym.Env[Any, Any]:
        """Wrap one env of a training VecEnv as this trainer needs it.

        Usable as ``make_vec_env(..., wrapper_class=Trainer.wrap_training_env)``: DAgger and
        BC add :class:`QueryExpert`; rollout-based trainers add state cloning too.

        Args:
            env: One env.
            expert: The expert that labels it.

        Returns:
            The wrapped env.
        """
        return QueryExpert(env, expert)

    @staticmethod
    def _resolve_expert_for_id(env_id: str, expert: Any) -> Expert:
        if expert is not None:
            return as_expert(expert, gym.make(env_id).action_space)
        return expert_for(env_id)

    @staticmethod
    def _resolve_expert_for_env(env: gym.Env[Any, Any], expert: Any) -> Expert:
        if expert is not None:
            return as_expert(expert, env.action_space)
        return expert_for(env)

    def _resolve_expert(self) -> Expert:
        """The expert as an :class:`Expert`, checked against the training env."""
        assert self.env is not None
        if self.expert is None:
            spec = self.env.get_attr("spec", [0])[0]
            if spec is None:
                raise ValueError(
                    f"{type(self).__name__} needs an expert: pass expert=... (an SB3 model, a "
                    "callable, a dagger_gym Expert, or 'env')."
                )
            self.expert = expert_for(spec.id)
        self.expert = as_expert(self.expert, self.action_space)
        check_action_space(self.expert, self.action_space, where="training env")
        return self.expert

    # ------------------------------------------------------------------ setup
    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self.policy = self.policy_class(  # type: ignore[assignment]
            self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs
        ).to(self.device)
        self._setup_learner()
        if self.dataset is None:
            self.dataset = self._make_dataset()
        self._rng = np.random.default_rng(self.seed)
        self._evaluator: RoundEvaluator | None = None

    def _setup_learner(self) -> None:
        self.learner = make_learner(copy.deepcopy(self._learner_arg), **self.learner_kwargs)
        # Composite policies (mixtures, one policy per time step) have no joint optimizer:
        # their trainers attach the learner to each component they train.
        if self._has_optimizer():
            self._attach_learner(self.policy, self.policy.optimizer)

    def _has_optimizer(self) -> bool:
        return getattr(self.policy, "optimizer", None) is not None

    def _attach_learner(self, policy: torch.nn.Module, optimizer: torch.optim.Optimizer) -> None:
        """Point the learner at the policy (or component) it trains next."""
        assert self.learner is not None
        self.learner.setup(policy, optimizer, self.device, seed=self.seed, loss_fn=self._loss_fn())

    def _loss_fn(self) -> Any:
        """The per-sample loss the learner minimises (None: the learner's default, NLL)."""
        return None

    def _optimizers(self) -> list[torch.optim.Optimizer]:
        """Optimizers whose learning rate follows ``learning_rate`` (SB3's schedule)."""
        return [self.policy.optimizer] if self._has_optimizer() else []

    def _make_dataset(self) -> AggregatedDataset:
        return AggregatedDataset(self.observation_space, self.action_space)

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "expert",
            "dataset",
            "learner",
            "_evaluator",
            "_best_state",
            "eval_env_arg",
            "_labels",
            "_labeller",
            "_episode_ids",
            "_episode_steps",
        ]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return (["policy", "policy.optimizer"] if self._has_optimizer() else ["policy"]), []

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
                label every step).
            callback: SB3 callback(s), called after every vectorised env step; one returning
                False stops training at once.
            log_interval: Rounds between logger dumps.
            tb_log_name: TensorBoard run name.
            reset_num_timesteps: Whether to restart the step counter.
            progress_bar: Show a progress bar (tqdm + rich).

        Returns:
            self.
        """
        self._resolve_expert()
        sb3_resets = reset_num_timesteps or self._last_obs is None
        needs_labels = sb3_resets or self._labels is None
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        if needs_labels:
            if not sb3_resets:
                self._last_obs = self.env.reset()  # type: ignore[union-attr, assignment]
            self._start_labels()
        callback.on_training_start(locals(), globals())
        keep_going = True
        while keep_going and self.num_timesteps < total_timesteps and not self._finished():
            keep_going = self._run_round(callback, total_timesteps, log_interval)
        callback.on_training_end()
        if self.return_best and self._best_state is not None:
            self._restore_policy(self._best_state)
        return self

    def _finished(self) -> bool:
        """Whether the algorithm has no round left to run (forward training's last step)."""
        return False

    def _snapshot_policy(self) -> Any:
        """A copy of the current policy, to restore if it turns out the best round's."""
        return copy.deepcopy(self.policy.state_dict())

    def _restore_policy(self, snapshot: Any) -> None:
        self.policy.load_state_dict(snapshot)

    def _run_round(self, callback: BaseCallback, total_timesteps: int, log_interval: int) -> bool:
        assert self.dataset is not None and self.learner is not None
        self._round += 1
        self._update_current_progress_remaining(self.num_timesteps, total_timesteps)
        self._update_learning_rate(self._optimizers())
        start = len(self.dataset)
        steps = min(self.rollout_steps, total_timesteps - self.num_timesteps)
        tic = time.perf_counter()
        executed_before, collected_before = self._expert_actions_executed, self._steps_collected
        completed = self._collect_round(callback, steps)
        collect_time = time.perf_counter() - tic
        new_indices = np.arange(start, len(self.dataset))
        if not completed:
            return False
        if len(new_indices) == 0:
            return False  # the step budget ran out before this round labelled anything
        tic = time.perf_counter()
        round_stats = self._update_policy(new_indices)
        update_time = time.perf_counter() - tic
        round_stats.update(self._evaluate_round())
        executed = self._expert_actions_executed - executed_before
        collected = max(self._steps_collected - collected_before, 1)
        round_stats.update(
            {
                "round": self._round,
                "expert_labels": len(self.dataset),
                "expert_action_fraction": executed / collected,
                "collect_time": collect_time,
                "update_time": update_time,
                "timesteps": self.num_timesteps,
            }
        )
        self.round_history.append(round_stats)
        self._log_round(round_stats, log_interval)
        self._checkpoint()
        return True

    def _collect_round(self, callback: BaseCallback, n_steps: int) -> bool:
        """Collect a round of ``n_steps`` (whole vectorised steps; see :meth:`_round_progress`)."""
        assert self.env is not None and self.dataset is not None
        n_envs = self.env.num_envs
        callback.on_rollout_start()
        start, taken = len(self.dataset), 0
        while self._round_progress(start, taken) < n_steps:
            if taken and self.num_timesteps >= self._total_timesteps:
                break  # the step budget ran out before the round filled (forward training)
            taken += n_envs
            obs, labels = self._last_obs, self._labels
            actions, from_expert = self._behaviour_actions(obs, labels)
            self._record(obs, labels)
            new_obs, rewards, dones, infos = self.env.step(actions)
            self.num_timesteps += n_envs
            self._steps_collected += n_envs
            self._expert_actions_executed += int(np.sum(from_expert))
            self._update_info_buffer(infos, dones)
            self._labels = self._labeller.after_step(new_obs, infos, dones)
            self._advance_episodes(dones)
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones
            self._after_step()
            callback.update_locals(locals())
            if not callback.on_step():
                callback.on_rollout_end()
                return False
        callback.on_rollout_end()
        return True

    def _round_progress(self, start: int, steps_taken: int) -> int:
        """How much of the round is collected: env steps (forward training counts labels)."""
        return steps_taken

    def _after_step(self) -> None:
        """Called after every vectorised step (forward training cuts episodes here)."""

    def _record(self, obs: Any, labels: np.ndarray) -> None:
        """Add this step's (observation, label) pairs to D (trainers may keep some, add costs)."""
        self._record_rows(obs, labels, np.ones(len(labels), dtype=bool))

    def _record_rows(
        self, obs: Any, labels: np.ndarray, mask: np.ndarray, costs: np.ndarray | None = None
    ) -> None:
        """Add the envs ``mask`` selects (with their cost vectors, if any) to D."""
        assert self.dataset is not None
        if mask.all():
            rows = obs
        else:
            rows = select_rows(obs, mask)
        self.dataset.extend(
            rows,
            labels[mask],
            round_number=self._round,
            episodes=self._episode_ids[mask],
            steps=self._episode_steps[mask],
            costs=costs,
        )

    def _behaviour_actions(self, obs: Any, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Who acts during collection: returns the actions and a mask of expert actions.

        The base runs the learner alone; :class:`~dagger_gym.trainers.DAgger` mixes in the
        expert with probability beta_i, :class:`~dagger_gym.trainers.BC` runs the expert.
        """
        actions = self._learner_actions(obs)
        return actions, np.zeros(len(labels), dtype=bool)

    def _learner_actions(self, obs: Any) -> np.ndarray:
        actions, _ = self.policy.predict(obs, deterministic=self.deterministic_rollouts)
        return np.asarray(actions)

    def _mix(
        self, labels: np.ndarray, learner_actions: np.ndarray, use_expert: np.ndarray
    ) -> np.ndarray:
        mask = use_expert.reshape((-1,) + (1,) * (labels.ndim - 1))
        return np.where(mask, labels, learner_actions.astype(labels.dtype, copy=False))

    def _update_policy(self, new_indices: np.ndarray) -> dict[str, float]:
        """Score pi_hat_i on D_i (online loss), then let the learner choose pi_hat_(i+1)."""
        assert self.dataset is not None and self.learner is not None
        online_loss = self.learner.mean_loss(self.dataset, new_indices)
        self._online_losses.append(online_loss)
        stats = self.learner.update(self.dataset, new_indices, self._round)
        hindsight = self._hindsight_loss()
        stats.update(
            {
                "online_loss": online_loss,
                "regret_estimate": float(np.mean(self._online_losses)) - hindsight,
            }
        )
        return stats

    def _hindsight_loss(self) -> float:
        """Loss of the new policy on every round's data (rounds weighted equally, eq. 2).

        The new policy stands in for the best policy in hindsight, so that ``online loss -
        this`` estimates the average regret of equation 3.
        """
        assert self.dataset is not None and self.learner is not None
        rounds = self.dataset.rounds
        losses = [
            self.learner.mean_loss(self.dataset, np.flatnonzero(rounds == r))
            for r in np.unique(rounds)
        ]
        return float(np.nanmean(losses)) if losses else float("nan")

    # ------------------------------------------------------------------ labels and episodes
    def _start_labels(self) -> None:
        """Label the first observations of freshly reset envs and start their episodes."""
        assert self.env is not None and isinstance(self.expert, Expert)
        self._labeller = ExpertLabeller(self.env, self.expert)
        self._labels = self._labeller.after_reset(self._last_obs)
        n_envs = self.env.num_envs
        self._episode_ids = self._next_episode + np.arange(n_envs)
        self._next_episode += n_envs
        self._episode_steps = np.zeros(n_envs, dtype=np.int64)
        self._last_episode_starts = np.ones(n_envs, dtype=bool)

    def _advance_episodes(self, dones: np.ndarray) -> None:
        self._episode_steps += 1
        for i in np.flatnonzero(dones):
            self._episode_ids[i] = self._next_episode
            self._next_episode += 1
            self._episode_steps[i] = 0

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
        stats = self._evaluator.evaluate(self.policy, self.env)
        if stats["eval_mean_reward"] > self.best_mean_reward or self._best_state is None:
            self.best_mean_reward = stats["eval_mean_reward"]
            self.best_round = self._round
            self._best_state = self._snapshot_policy()
        return stats

    # ------------------------------------------------------------------ logging
    def _log_round(self, stats: dict[str, float], log_interval: int) -> None:
        prefix = self.log_prefix
        for key, value in stats.items():
            if key.startswith("eval_"):
                self.logger.record(f"eval/{key[5:]}", value)
            elif key in ("collect_time", "update_time"):
                self.logger.record(f"time/{key}", value)
            elif key == "timesteps":
                self.logger.record("time/total_timesteps", value)
            else:
                self.logger.record(f"{prefix}/{key}", value)
        self.logger.record(f"{prefix}/best_round", self.best_round)
        if self.ep_info_buffer:
            self.logger.record(
                "rollout/ep_rew_mean", float(np.mean([e["r"] for e in self.ep_info_buffer]))
            )
            self.logger.record(
                "rollout/ep_len_mean", float(np.mean([e["l"] for e in self.ep_info_buffer]))
            )
        if self._round % max(log_interval, 1) == 0:
            self.logger.dump(step=self.num_timesteps)

    # ------------------------------------------------------------------ saving and resuming
    def save_dataset(self, path: str | os.PathLike[str]) -> Path:
        """Write the aggregated dataset (atomically) next to the model."""
        assert self.dataset is not None
        return self.dataset.save(path)

    def load_dataset(self, path: str | os.PathLike[str]) -> AggregatedDataset:
        """Read a dataset saved by :meth:`save_dataset` and make it this trainer's D.

        Samples of rounds after this trainer's last completed round (a run killed between
        writing the dataset and the model) are dropped, so the dataset and the round counter
        agree.
        """
        dataset = AggregatedDataset.load(path, self.observation_space, self.action_space)
        dataset.truncate_to_round(self._round)
        self.dataset = dataset
        if len(dataset):
            self._next_episode = max(self._next_episode, int(dataset.episodes.max()) + 1)
        return dataset

    def _checkpoint(self) -> None:
        if self.checkpoint_dir is None:
            return
        folder = Path(self.checkpoint_dir)
        self.save_dataset(folder / "dataset.npz")
        temporary = folder / ".model.tmp.zip"
        self.save(temporary)
        os.replace(temporary, folder / "model.zip")

    @classmethod
    def resume(
        cls: type[SelfImitation],
        checkpoint_dir: str | os.PathLike[str],
        env: GymEnv | None = None,
        expert: Expert | Any = None,
        **kwargs: Any,
    ) -> SelfImitation:
        """Continue a run from its ``checkpoint_dir``: the last complete round is kept.

        Args:
            checkpoint_dir: The folder given as ``checkpoint_dir`` to the run.
            env: The training env (the model's saved env is not restored).
            expert: The expert (experts are not saved with a model).
            **kwargs: Passed to :meth:`load`.

        Returns:
            The trainer; call ``learn(..., reset_num_timesteps=False)`` to go on.
        """
        folder = Path(checkpoint_dir)
        model = cls.load(folder / "model.zip", env=env, expert=expert, **kwargs)
        model.load_dataset(folder / "dataset.npz")
        return model

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        """Set a new training env (plain envs are wrapped to label themselves)."""
        if isinstance(env, gym.Env) and self.expert is not None:
            env = self._prepare_env(env, self.expert, 1)  # type: ignore[assignment]
        super().set_env(env, force_reset)
        self._labels = None  # type: ignore[assignment]
