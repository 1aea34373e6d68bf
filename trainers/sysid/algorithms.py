"""System identification trainers: DAgger (Algorithm 4.4), Batch (Algorithm 4.3) and Abbeel & Ng.

Each round collects transitions (x, u, x') on the real system, scores the current model on them
(the online loss of the reduction: the mean squared one-step error on data it has not been fitted
to), aggregates them, lets the online learner choose the next model (Follow-the-Regularized-
Leader for the linear models: :mod:`dagger_gym.sysid.models`), solves the optimal controller in
it (:func:`~dagger_gym.sysid.controllers.solve_controller`) and tests that controller on the real
system. The trainers differ only in who acts while collecting (:meth:`SysIDAlgorithm._plan`):

- :class:`DAggerSysID`: half the transitions from the exploration distribution nu, half from
  running the current controller (its own state distribution). Round 1 is all nu: the
  reference's initial guess T_1 is fitted to no data, so its controller carries no information.
- :class:`BatchSysID`: all from nu; the model of round i is fitted to all nu data so far, so its
  curve against data is Algorithm 4.3 run with that much data.
- :class:`AbbeelSysID` (Abbeel & Ng 2005): round 1 from nu (the expert's demonstrations, nu_e),
  then all from the newest controller.

The round loop is the library's one loop (:class:`~dagger_gym.trainers.sysid.base.
ModelBasedAlgorithm` on :class:`~dagger_gym.trainers.loop.rounds.RoundAlgorithm`): the same
budget, best-round tracking, evaluation seeds, round log, checkpoints, ``resume`` and file
messages as the imitation trainers. Collection steps the env one transition at a time
(:func:`~dagger_gym.sysid.collect_round`), each step asking the behaviour (nu or the current
controller) for one control. The constructor takes the model first and the env second, like
SB3's ``PPO("MlpPolicy", env)``, so that ``dagger_gym.runs.make_run`` builds these trainers as
it builds the others.
"""

from __future__ import annotations

import os
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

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
from dagger_gym.trainers.files.archive import Sections
from dagger_gym.trainers.loop.evaluation import evaluation_seed
from dagger_gym.trainers.loop.protocol import CollectedRound
from dagger_gym.trainers.sysid.base import ModelBasedAlgorithm

__all__ = ["MODEL_CLASSES", "AbbeelSysID", "BatchSysID", "DAggerSysID", "SysIDAlgorithm"]


class SysIDAlgorithm(ModelBasedAlgorithm):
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
        checkpoint_dir: If set, ``model.zip`` and ``dataset.npz`` are written there each round
            (:meth:`resume` continues from them, every transition kept).
        verbose: 0 silent, 1 round summaries.
        seed: Seed of every draw (episode seeds, noise, a neural model's weights).
        collector: Only ``"local"``: the transitions are collected in this process.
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
                f"{type(self).__name__} collects its transitions in this process; "
                f"collector={collector!r} is for the imitation trainers (DAgger, SEARN, ...): "
                'leave collector="local".'
            )
        self._init_archived(return_best, checkpoint_dir, verbose, seed)
        self.transitions_per_round = check_count(transitions_per_round, "transitions_per_round")
        self.n_eval_episodes = check_count(n_eval_episodes, "n_eval_episodes", minimum=0)
        self.exploration_kwargs = dict(exploration_kwargs or {})
        self.exploration = make_exploration(
            self.default_exploration if exploration is None else exploration,
            **self.exploration_kwargs,
        )
        self.model_kwargs = dict(model_kwargs or {})
        self.policies: list[AffineController] = []
        self.policy: AffineController | None = None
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
            self.model = self._build_model(model_class, n, seed)
            self.dataset = Transitions(n, self.task.u_ref.shape[1])
        if expert is not None and expert != "env" and not isinstance(expert, EnvExpert):
            raise ValueError(
                "system identification uses the env's own expert (expert_action(), for nu_e and "
                f"nu_en); pass expert=None, not {type(expert).__name__}."
            )

    def _build_model(self, model_class: Any, state_dim: int, seed: int | None) -> Any:
        """The learned model of the task (a subclass with another kind of model overrides)."""
        control_dim = self.task.u_ref.shape[1]
        return make_model(model_class, state_dim, control_dim, self.task, self.model_kwargs, seed)

    # ------------------------------------------------------------------ the reduction's pieces
    def _plan(self, size: int) -> tuple[int, int]:
        """How many of the round's ``size`` transitions come from nu and from the policy."""
        raise NotImplementedError

    def _act_policy(
        self, env: gym.Env[Any, Any], obs: np.ndarray, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        assert self.policy is not None
        return self.policy(obs, t)

    def _check_ready(self) -> None:
        super()._check_ready()
        if self.model is None:
            raise ValueError(f"{type(self).__name__} has no model: pass env= to the constructor.")

    def _collect_round(self, target: int) -> CollectedRound:
        """Transitions from nu and from the current controller (Algorithms 4.3, 4.4)."""
        assert self.env is not None
        size = min(self.transitions_per_round, target - self.num_timesteps)
        from_nu, from_policy = self._plan(size) if self.policy is not None else (size, 0)
        new, failures = collect_round(
            self.env,
            self.exploration,
            self._act_policy,
            (from_nu, from_policy),
            self._round_generator(),
            self.task.horizon,
            self._round,
        )
        self.num_timesteps += len(new)
        return CollectedRound(
            rows=new,
            completed=True,
            steps_collected=len(new),
            extras={
                "policy_fraction": from_policy / max(len(new), 1),
                "collection_failures": failures,
            },
        )

    def _round_stats(self, collected: CollectedRound) -> dict[str, float]:
        return {"transitions": len(self.dataset)}

    def _update(self, new_indices: np.ndarray) -> dict[str, float]:
        """The online loss of the current model on D_i, then the learner's step (FTRL/FTL)."""
        assert self.model is not None
        new = self.dataset.select(new_indices)
        steps = new.steps if self.model.time_varying else None
        online_loss = self.model.prediction_error(new.states, new.controls, new.next_states, steps)
        self.model.update(new.states, new.controls, new.next_states, steps)
        return {"online_loss": online_loss}

    def _learn_prior(self) -> None:
        if self.model is None:
            raise ValueError(
                f"{type(self).__name__} has no model yet: pass env= to the constructor before "
                "load_dataset."
            )
        steps = self.dataset.steps if self.model.time_varying else None
        data = self.dataset
        self.model.update(data.states, data.controls, data.next_states, steps)

    def _solve(self) -> dict[str, float]:
        """Optimal control in the learned model (the previous controller if the solver fails)."""
        assert self.model is not None
        stats: dict[str, float] = {"solver_failed": 0.0}
        try:
            self.policy = solve_controller(self.model, self.task)
        except (np.linalg.LinAlgError, ValueError):
            stats["solver_failed"] = 1.0  # keep the previous controller for this round
            if self.policy is None:
                raise
        self.policies.append(self.policy)
        return stats

    def _evaluate(self) -> dict[str, float] | None:
        """The controller's cost on the test episodes of the real system (the reference's y)."""
        if self.n_eval_episodes == 0:
            return None
        assert self.env is not None and self.policy is not None
        policy = self.policy
        result = evaluate_controller(
            self.env,
            lambda env, obs, t: policy(obs, t),
            self.n_eval_episodes,
            evaluation_seed(self.seed),
            self.task.horizon,
        )
        stats = {f"eval_{key}": value for key, value in result.items()}
        stats["eval_mean_reward"] = -result["mean_cost"]  # higher is better, SB3's convention
        return stats

    def _snapshot_policy(self) -> AffineController | None:
        return self.policy  # a solved controller is never changed afterwards

    def _restore_policy(self, snapshot: AffineController) -> None:
        self.policy = snapshot

    @property
    def best_cost(self) -> float:
        """The test cost of the best round's controller (inf before the first evaluation)."""
        return -self.best.score

    @property
    def best_policy(self) -> AffineController | None:
        """The controller of lowest test cost so far (None before the first evaluated round)."""
        return self.best.snapshot  # type: ignore[no-any-return]

    def evaluate_expert(self, n_episodes: int | None = None) -> dict[str, float]:
        """The expert's cost on the same test episodes as the controllers' (the line L)."""
        assert self.env is not None
        return evaluate_controller(
            self.env,
            lambda env, obs, t: env.unwrapped.expert_action(),
            self.n_eval_episodes if n_episodes is None else n_episodes,
            evaluation_seed(self.seed),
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
        if self.model is None:
            raise ValueError(
                "nothing to save: this trainer has no model (it was built without env)."
            )
        return {
            "model_class": type(self.model).__name__,
            "exploration": self.exploration.name,
            "exploration_kwargs": self.exploration.hyperparameters(),
            "transitions_per_round": self.transitions_per_round,
            "n_eval_episodes": self.n_eval_episodes,
        }

    def _sections(self) -> Sections:
        assert self.model is not None
        sections = {"model": self.model.to_arrays()}
        if self.policy is not None:
            sections["policy"] = self.policy.to_arrays()
        if self.best.snapshot is not None:
            sections["best_policy"] = self.best.snapshot.to_arrays()
        return sections

    def _best_from_archive(self, sections: Sections) -> Any:
        best = sections.get("best_policy")
        return None if best is None else self._controller_from_arrays(best)

    @classmethod
    def _model_from_arrays(cls, config: dict[str, Any], arrays: dict[str, np.ndarray]) -> Any:
        """The saved model (a subclass with another kind of model overrides)."""
        return MODEL_CLASSES[config["model_class"]].from_arrays(arrays)

    @staticmethod
    def _controller_from_arrays(arrays: dict[str, np.ndarray]) -> Any:
        """A saved controller (a subclass with another kind of controller overrides)."""
        return AffineController.from_arrays(arrays)

    @classmethod
    def _from_archive(
        cls,
        config: dict[str, Any],
        sections: Sections,
        env: Any,
        **kwargs: Any,
    ) -> SysIDAlgorithm:
        model = cls._model_from_arrays(config, sections["model"])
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
        policy = sections.get("policy")
        trainer.policy = cls._controller_from_arrays(policy) if policy else None
        if trainer.observation_space is None:  # what `dagger-gym eval` checks against its env
            shape = (model.state_dim,)
            trainer.observation_space = gym.spaces.Box(-np.inf, np.inf, shape, np.float64)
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
