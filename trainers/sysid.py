"""System identification trainers: DAgger (Algorithm 4.4), Batch (Algorithm 4.3) and Abbeel & Ng.

Each round collects transitions (x, u, x') on the real system, scores the current model on them
(the online loss of the reduction: the mean squared one-step error on data it has not been fitted
to), aggregates them, lets the online learner choose the next model (Follow-the-Regularized-
Leader for the linear models: :mod:`dagger_gym.sysid.models`), solves the optimal controller in
it (:func:`~dagger_gym.sysid.policies.solve_controller`) and tests that controller on the real
system. The trainers differ only in who acts while collecting (:meth:`SysIDAlgorithm._plan`):

- :class:`DAggerSysID`: half the transitions from the exploration distribution nu, half from
  running the current controller (its own state distribution). Round 1 is all nu: the
  reference's initial guess T_1 is fitted to no data, so its controller carries no information.
- :class:`BatchSysID`: all from nu; the model of round i is fitted to all nu data so far, so its
  curve against data is Algorithm 4.3 run with that much data.
- :class:`AbbeelSysID` (Abbeel & Ng 2005): round 1 from nu (the expert's demonstrations, nu_e),
  then all from the newest controller.

Why not :class:`~dagger_gym.trainers.ImitationAlgorithm`: that base is SB3's ``BaseAlgorithm``
around a torch policy trained on (observation, expert label) pairs. Here the policy is a
controller solved from a model, not a trained network (no optimizer, no policy class, no
learning rate), the data are transitions, not labels, and the collector must restart episodes
with a behaviour that reads the env's targets and expert. What fits is shared: the round log
(:func:`~dagger_gym.trainers.round_log.log_round`, so the keys and the SB3 logger are the same),
the atomic checkpoints (:func:`~dagger_gym.trainers.checkpoint.write_checkpoint`), seeding from
one generator, and saving without pickle (a ``.npz``: :mod:`dagger_gym.sysid.serialization`).
The constructor takes the model first and the env second, like SB3's ``PPO("MlpPolicy", env)``,
so that ``dagger_gym.runs.make_run`` builds these trainers as it builds the others.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import gymnasium as gym
import numpy as np
from stable_baselines3.common.logger import Logger, configure

from dagger_gym.experts.base import EnvExpert
from dagger_gym.sysid import (
    MODEL_CLASSES,
    AffineController,
    ControlTask,
    DynamicsModel,
    ExplorationDistribution,
    Transitions,
    check_count,
    collect_round,
    evaluate_controller,
    make_exploration,
    make_model,
    single_env,
    solve_controller,
)
from dagger_gym.sysid.serialization import read_archive, write_archive
from dagger_gym.trainers.checkpoint import check_checkpoint_dir, write_checkpoint
from dagger_gym.trainers.round_log import log_round

__all__ = ["MODEL_CLASSES", "AbbeelSysID", "BatchSysID", "DAggerSysID", "SysIDAlgorithm"]

SelfSysID = TypeVar("SelfSysID", bound="SysIDAlgorithm")


class SysIDAlgorithm:
    """Rounds of model-based RL with a learned model (reference §4.3).

    Args:
        model_class: The model class, its name (``"LinearModel"``, ``"TimeVaryingLinearModel"``,
            ``"NeuralModel"``), a model instance (copied), or ``"auto"``: time-varying for a
            task whose target changes over time (the funnel), else linear.
        env: An env id or a Gymnasium env (a control task: ``target(t)``, ``horizon``,
            ``expert_action()``, ``info["cost"]``, ``cost_matrices()`` unless ``state_cost``
            and ``control_cost`` are given).
        exploration: nu: ``"t"``, ``"e"``, ``"en"`` (:mod:`dagger_gym.sysid.exploration`) or
            an :class:`~dagger_gym.sysid.ExplorationDistribution`.
        transitions_per_round: Transitions collected per round (m of Algorithm 4.4).
        n_eval_episodes: Test episodes of each round's controller on the real system (0: none,
            and the last controller is returned).
        return_best: Return the controller of lowest test cost; False returns the last.
        exploration_kwargs: Arguments of an exploration given by name (``noise_std``; nu_t
            also ``state_std`` and ``segment_length``).
        model_kwargs: Arguments of the model class (``regularization``, ``prior``, ...).
        state_cost: Q of the quadratic cost (default: the env's ``cost_matrices()``).
        control_cost: R of the quadratic cost (default: the env's).
        env_kwargs: Arguments of an env given by id.
        expert: Accepted for the library's run builder; only the env's own expert is used.
        checkpoint_dir: If set, ``model.zip`` and ``dataset.npz`` are written there each round.
        verbose: 0 silent, 1 round summaries.
        seed: Seed of every draw (episode seeds, noise, a neural model's weights).
        collector: Only ``"local"``: the batched env is already one numpy call per step.
    """

    log_prefix: ClassVar[str] = "sysid"
    default_exploration: ClassVar[str] = "en"

    def __init__(
        self,
        model_class: str | type[DynamicsModel] | DynamicsModel = "auto",
        env: str | gym.Env[Any, Any] | None = None,
        exploration: str | ExplorationDistribution | None = None,
        transitions_per_round: int = 1000,
        n_eval_episodes: int = 10,
        return_best: bool = True,
        exploration_kwargs: dict[str, Any] | None = None,
        model_kwargs: dict[str, Any] | None = None,
        state_cost: Any = None,
        control_cost: Any = None,
        env_kwargs: dict[str, Any] | None = None,
        expert: Any = None,
        checkpoint_dir: str | os.PathLike[str] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        collector: str = "local",
    ) -> None:
        if collector != "local":
            raise ValueError(
                f"{type(self).__name__} collects its transitions in one batched env (one numpy "
                f"call steps every trajectory of a round); collector={collector!r} is for the "
                'imitation trainers (DAgger, SEARN, ...): leave collector="local".'
            )
        if expert is not None and expert != "env" and not isinstance(expert, EnvExpert):
            raise ValueError(
                "system identification uses the env's own expert (expert_action(), for nu_e and "
                f"nu_en); pass expert=None, not {type(expert).__name__}."
            )
        self.transitions_per_round = check_count(transitions_per_round, "transitions_per_round")
        self.n_eval_episodes = check_count(n_eval_episodes, "n_eval_episodes", minimum=0)
        self.return_best = bool(return_best)
        self.exploration_kwargs = dict(exploration_kwargs or {})
        self.exploration = make_exploration(
            self.default_exploration if exploration is None else exploration,
            **self.exploration_kwargs,
        )
        self.model_kwargs = dict(model_kwargs or {})
        self.checkpoint_dir = check_checkpoint_dir(checkpoint_dir)
        self.verbose = verbose
        self.seed = seed
        self._rng = np.random.default_rng(seed)
        self._logger: Logger | None = None
        self.ep_info_buffer: list[dict[str, float]] = []  # read by log_round; no Monitor here
        self.num_timesteps = 0
        self._round = 0
        self.round_history: list[dict[str, float]] = []
        self.policies: list[AffineController] = []
        self.policy: AffineController | None = None
        self.best_round = 0
        self.best_cost = np.inf
        self._best_policy: AffineController | None = None
        self._model_arg = model_class
        self.env: gym.Env[Any, Any] | None = None
        self.model: DynamicsModel | None = None
        self.observation_space: gym.Space[Any] | None = None
        self.action_space: gym.Space[Any] | None = None
        if env is not None:
            self.env = single_env(env, dict(env_kwargs or {}))
            self.observation_space = self.env.observation_space
            self.action_space = self.env.action_space
            self.task = ControlTask.from_env(self.env, state_cost, control_cost)
            n = int(np.prod(self.env.observation_space.shape))
            self.model = make_model(
                model_class, n, self.task.u_ref.shape[1], self.task, self.model_kwargs, seed
            )
            self.dataset = Transitions(n, self.task.u_ref.shape[1])

    @staticmethod
    def wrap_training_env(env: gym.Env[Any, Any], expert: Any = None) -> gym.Env[Any, Any]:
        """No wrapper: the behaviours query the env's expert and targets themselves."""
        return env

    # ------------------------------------------------------------------ setup
    @property
    def logger(self) -> Logger:
        """SB3's logger (stdout with ``verbose=1``, else silent until :meth:`set_logger`)."""
        if self._logger is None:
            self._logger = configure(None, ["stdout"] if self.verbose >= 1 else [])
        return self._logger

    def set_logger(self, logger: Logger) -> None:
        """Log to ``logger`` (e.g. ``stable_baselines3.common.logger.configure(folder, ...)``)."""
        self._logger = logger

    # ------------------------------------------------------------------ the round loop
    def learn(
        self: SelfSysID,
        total_timesteps: int,
        callback: Callable[[SysIDAlgorithm, dict[str, float]], bool | None] | None = None,
        log_interval: int = 1,
        progress_bar: bool = False,
    ) -> SelfSysID:
        """Run rounds until ``total_timesteps`` more transitions have been collected.

        Args:
            total_timesteps: Transitions to collect (the last round may be short).
            callback: Called as ``callback(trainer, round_stats)`` after each round; ``False``
                stops.
            log_interval: Rounds between logger dumps.
            progress_bar: Accepted for SB3's signature (rounds are logged instead).

        Returns:
            self.
        """
        total = check_count(int(total_timesteps), "total_timesteps")
        if self.env is None or self.model is None:
            raise ValueError(f"{type(self).__name__} has no env: pass env= to the constructor.")
        target = self.num_timesteps + total
        while self.num_timesteps < target:
            size = min(self.transitions_per_round, target - self.num_timesteps)
            stats = self._run_round(size, log_interval)
            if callback is not None and callback(self, stats) is False:
                break
        if self.return_best and self._best_policy is not None:
            self.policy = self._best_policy
        return self

    def _plan(self, size: int) -> tuple[int, int]:
        """How many of the round's ``size`` transitions come from nu and from the policy."""
        raise NotImplementedError

    def _act_policy(
        self, env: gym.Env[Any, Any], obs: np.ndarray, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        assert self.policy is not None
        return self.policy(obs, t)

    def _run_round(self, size: int, log_interval: int) -> dict[str, float]:
        assert self.env is not None and self.model is not None
        self._round += 1
        from_nu, from_policy = self._plan(size) if self.policy is not None else (size, 0)
        sizes, horizon = (from_nu, from_policy), self.task.horizon
        new, failures = collect_round(
            self.env, self.exploration, self._act_policy, sizes, self._rng, horizon, self._round
        )
        self.num_timesteps += len(new)
        steps = new.steps if self.model.time_varying else None
        online_loss = self.model.prediction_error(new.states, new.controls, new.next_states, steps)
        self.dataset.extend(new)
        self.model.update(new.states, new.controls, new.next_states, steps)
        stats: dict[str, float] = {
            "round": self._round,
            "transitions": len(self.dataset),
            "online_loss": online_loss,
            "policy_fraction": from_policy / max(len(new), 1),
            "collection_failures": failures,
        }
        stats.update(self._solve_and_test())
        stats["timesteps"] = self.num_timesteps
        self.round_history.append(stats)
        log_round(self, stats, log_interval)
        if self.checkpoint_dir is not None:
            write_checkpoint(self, self.checkpoint_dir)
        return stats

    def _solve_and_test(self) -> dict[str, float]:
        assert self.model is not None and self.env is not None
        stats: dict[str, float] = {"solver_failed": 0.0}
        try:
            self.policy = solve_controller(self.model, self.task)
        except (np.linalg.LinAlgError, ValueError):
            stats["solver_failed"] = 1.0  # keep the previous controller for this round
            if self.policy is None:
                raise
        self.policies.append(self.policy)
        if self.n_eval_episodes == 0:
            self._best_policy = None
            return stats
        result = evaluate_controller(
            self.env,
            lambda env, obs, t: self.policy(obs, t),  # type: ignore[misc]
            self.n_eval_episodes,
            self._eval_seed,
            self.task.horizon,
        )
        if result["mean_cost"] < self.best_cost or self._best_policy is None:
            self.best_cost, self.best_round = result["mean_cost"], self._round
            self._best_policy = self.policy
        stats.update({f"eval_{key}": value for key, value in result.items()})
        stats["eval_mean_reward"] = -result["mean_cost"]  # SB3's convention, for plots
        return stats

    @property
    def _eval_seed(self) -> int:
        return 10_000 + (self.seed or 0)

    @property
    def best_policy(self) -> AffineController | None:
        """The controller of lowest test cost so far (None before the first evaluated round)."""
        return self._best_policy

    def evaluate_expert(self, n_episodes: int | None = None) -> dict[str, float]:
        """The expert's cost on the same test episodes as the controllers' (the line L)."""
        assert self.env is not None
        return evaluate_controller(
            self.env,
            lambda env, obs, t: env.unwrapped.expert_action(),  # type: ignore[attr-defined]
            self.n_eval_episodes if n_episodes is None else n_episodes,
            self._eval_seed,
            self.task.horizon,
        )

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict`` with the returned controller (``state``: each env's time step)."""
        if self.policy is None:
            raise ValueError(f"{type(self).__name__} has no controller yet: call learn() first.")
        return self.policy.predict(observation, state, episode_start, deterministic)

    # ------------------------------------------------------------------ files
    def _config(self) -> dict[str, Any]:
        assert self.model is not None
        return {
            "algorithm": type(self).__name__,
            "model_class": type(self.model).__name__,
            "exploration": self.exploration.name,
            "exploration_kwargs": self.exploration.hyperparameters(),
            "transitions_per_round": self.transitions_per_round,
            "n_eval_episodes": self.n_eval_episodes,
            "return_best": self.return_best,
            "seed": self.seed,
            "round": self._round,
            "num_timesteps": self.num_timesteps,
            "best_round": self.best_round,
            "round_history": self.round_history,
        }

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the settings, history, model and returned controller (no pickle)."""
        if self.model is None:
            raise ValueError(
                "nothing to save: this trainer has no model (it was built without env)."
            )
        policy = self.policy.to_arrays() if self.policy is not None else None
        return write_archive(path, self._config(), self.model.to_arrays(), policy)

    def save_dataset(self, path: str | os.PathLike[str]) -> Path:
        """Write the aggregated transitions (``.npz``)."""
        return self.dataset.save(path)

    @classmethod
    def load(
        cls: type[SelfSysID],
        path: str | os.PathLike[str],
        env: str | gym.Env[Any, Any] | None = None,
        **kwargs: Any,
    ) -> SelfSysID:
        """A trainer saved with :meth:`save`; with ``env`` it can go on learning.

        Raises:
            ValueError: For a file of another trainer or not written by :meth:`save`.
        """
        config, model_arrays, policy_arrays = read_archive(path)
        if config["algorithm"] != cls.__name__:
            raise ValueError(f"{path} holds a {config['algorithm']}, not a {cls.__name__}.")
        model_class = MODEL_CLASSES[config["model_class"]]
        model = model_class.from_arrays(model_arrays)
        settings = {
            key: config[key]
            for key in ("transitions_per_round", "n_eval_episodes", "return_best", "seed")
        }
        settings.update(kwargs)
        trainer = cls(
            model,
            env,
            config["exploration"],
            exploration_kwargs=config["exploration_kwargs"],
            **settings,
        )
        trainer.model = model
        trainer.policy = AffineController.from_arrays(policy_arrays) if policy_arrays else None
        if trainer.observation_space is None:  # what `dagger-gym eval` checks against its env
            shape = (model.state_dim,)
            trainer.observation_space = gym.spaces.Box(-np.inf, np.inf, shape, np.float64)
        trainer._round, trainer.num_timesteps = config["round"], config["num_timesteps"]
        trainer.round_history, trainer.best_round = config["round_history"], config["best_round"]
        return trainer


class DAggerSysID(SysIDAlgorithm):
    """DAgger for system identification (Algorithm 4.4): half nu, half the current controller.

    Example:
        >>> from dagger_gym.trainers.sysid import DAggerSysID
        >>> model = DAggerSysID("LinearModel", "DaggerGym/HelicopterHover-v0", exploration="e")
        >>> model.learn(10_000)  # doctest: +SKIP
    """

    def _plan(self, size: int) -> tuple[int, int]:
        return size - size // 2, size // 2


class BatchSysID(SysIDAlgorithm):
    """The batch algorithm (Algorithm 4.3): every transition from nu, the fit on all of them."""

    def _plan(self, size: int) -> tuple[int, int]:
        return size, 0


class AbbeelSysID(SysIDAlgorithm):
    """Abbeel & Ng (2005): the expert's data (nu_e) first, then the newest controller's only."""

    default_exploration = "e"

    def _plan(self, size: int) -> tuple[int, int]:
        return 0, size
