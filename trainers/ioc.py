"""Inverse optimal control with unknown dynamics: DAgger for IOC (Algorithm 5.4, reference §5.3).

Every IOC method needs the dynamics; Algorithm 5.4 removes that need. It alternates between
solving the IOC problem in the current learned model and running the resulting policy on the
real system, adding its transitions to the model's data with a no-regret learner (here
Dirichlet counts per terrain and action, :class:`~dagger_gym.ioc.OutcomeModel`:
Follow-the-Regularized-Leader on the log loss). No exploration distribution is needed.

- :class:`DAggerIOC`: round 1 solves IOC in the model of the demonstrations' own transitions
  (and the prior); each round runs the current policy on the training sites, adds its
  transitions, updates the model and re-solves IOC (warm-started from the last weights).
- :class:`BatchIOC`: the model of the demonstrations' transitions only; its rounds run its
  policy (so its curve is measured like the others') but never learn from it.
- :class:`OracleIOC`: the true model (the upper line: what IOC would do with known dynamics).

The task is a family of tabular sites sharing one cost and one physics (``DaggerGym/Rover-v0``:
``site(i)``, ``transition_matrix(outcome_probabilities, i)``, ``terminal_cost(i)``,
``expert_demonstrations(n)``, ``with_split("test")``, ``outcome_model_shape``, and for the
evaluation only ``true_weights`` and ``expert_value(i)``, and ``info["terrain"]``,
``info["outcome"]`` at each step). The IOC solver is the first argument, as SB3's policy is:
``"maxent"`` (maximum causal entropy) or ``"margin"`` (max-margin planning). Logged per round:
``ioc/online_loss`` (the model's log loss on the round's new transitions before it learns
from them), ``ioc/feature_error`` (epsilon_ioc: the demonstrations' feature counts against
the plan's, in the learned model), and the true cost of the policy relative to the expert's,
on the training sites (``eval/train_cost_ratio``) and on new sites (``eval/test_cost_ratio``),
computed exactly by policy evaluation in the true model. The learner never sees the true cost,
so the returned policy is the last round's (``return_best=False``); ``eval/mean_reward`` is
minus the training ratio, for SB3's logs and a best round if one is asked for.
"""

from __future__ import annotations

import os
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from dagger_gym.ioc import (
    IOCProblem,
    OutcomeModel,
    max_margin_planning_problems,
    maxent_ioc_problems,
    value_plan,
)
from dagger_gym.sysid import Transitions, check_count, single_env
from dagger_gym.trainers.files.archive import Sections
from dagger_gym.trainers.loop.protocol import CollectedRound
from dagger_gym.trainers.sysid.base import ModelBasedAlgorithm

__all__ = ["SOLVERS", "BatchIOC", "DAggerIOC", "IOCAlgorithm", "OracleIOC"]

SOLVERS = ("maxent", "margin")
"""The IOC solvers, by their names as a trainer's first argument."""


def policy_cost(
    P: np.ndarray, cost: np.ndarray, policy: np.ndarray, terminal: np.ndarray, start: int
) -> float:
    """The expected total cost of a one-hot time-varying policy (H, S, A) from ``start``."""
    V = np.asarray(terminal, dtype=np.float64).copy()
    for t in range(len(policy) - 1, -1, -1):
        V = np.einsum("sa,sa->s", policy[t], cost + P @ V)
    return float(V[start])


class IOCAlgorithm(ModelBasedAlgorithm):
    """Rounds of IOC with a learned model (module docstring); a subclass says what it learns.

    Args:
        policy: The IOC solver: ``"maxent"`` or ``"margin"``.
        env: An env id or env of the task family (the training sites).
        n_demonstrations: Expert runs on the training sites (run i on site ``i % n_maps``).
        transitions_per_round: Transitions of the real system per round.
        l2: The solver's ridge on w (``maxent``) or its margin regulariser (``margin``).
        prior: The outcome model's Dirichlet count per outcome.
        return_best: Keep the round of best ``eval/mean_reward`` (False: the last round).
        env_kwargs: Arguments of an env given by id.
        expert: Accepted for the library's run builder; the env's own expert demonstrates.
        checkpoint_dir: If set, ``model.zip`` and ``dataset.npz`` are written there each round.
        verbose: 0 silent, 1 round summaries.
        seed: Seed of the demonstrations and of every round's episodes.
        collector: Only ``"local"``.

    Raises:
        ValueError: For an unknown solver, a bad count, or an env that is not such a task.
    """

    log_prefix: ClassVar[str] = "ioc"
    learns_model: ClassVar[bool] = True
    true_model: ClassVar[bool] = False

    def __init__(
        self,
        policy: str = "maxent",
        env: str | gym.Env[Any, Any] | None = None,
        n_demonstrations: int = 100,
        transitions_per_round: int = 400,
        l2: float = 0.1,
        prior: float = 1.0,
        return_best: bool = False,
        env_kwargs: dict[str, Any] | None = None,
        expert: Any = None,
        checkpoint_dir: str | os.PathLike[str] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        collector: str = "local",
    ) -> None:
        if collector != "local":
            raise ValueError(f"{type(self).__name__} collects in this process: leave collector.")
        if policy not in SOLVERS:
            raise ValueError(f"policy (the IOC solver) must be one of {SOLVERS}, got {policy!r}.")
        self._init_archived(return_best, checkpoint_dir, verbose, seed)
        self.solver = policy
        self.n_demonstrations = check_count(n_demonstrations, "n_demonstrations")
        self.transitions_per_round = check_count(transitions_per_round, "transitions_per_round")
        if not l2 > 0:
            raise ValueError(f"l2 must be positive, got {l2!r}; e.g. 0.1.")
        self.l2 = float(l2)
        self.prior = float(prior)
        self.env = None if env is None else single_env(env, dict(env_kwargs or {}))
        self.dataset = Transitions(1, 1)  # (terrain, action, outcome, step) of each move
        self.weights: np.ndarray | None = None
        self.plans: dict[int, np.ndarray] = {}
        self._solved_counts: np.ndarray | None = None  # the model counts the weights solve
        self._feature_error = float("nan")
        self.observation_space = None if self.env is None else self.env.observation_space
        self.action_space = None if self.env is None else self.env.action_space
        if self.env is not None:
            task = self.env.unwrapped
            for needed in ("site", "transition_matrix", "terminal_cost", "expert_demonstrations"):
                if not hasattr(task, needed):
                    raise ValueError(
                        f"{type(task).__name__} is not a family of tabular sites ({needed}() is "
                        "missing): IOC with unknown dynamics runs on DaggerGym/Rover-v0."
                    )
            self.task = task
            self.test_task = task.with_split("test")
            contexts, actions, outcomes = task.outcome_model_shape
            self.model = OutcomeModel(contexts, actions, outcomes, prior=self.prior)
            self.demonstrations = task.expert_demonstrations(
                self.n_demonstrations, seed=0 if seed is None else int(seed)
            )
            self._learn_demonstrations()

    # ------------------------------------------------------------------ data
    def _learn_demonstrations(self) -> None:
        """The demonstrations' own transitions: the model's first data (round 0 of D)."""
        rows = Transitions(1, 1)
        terrain, actions, outcomes, steps = [], [], [], []
        for run in self.demonstrations:
            site = self.task.site(run.map_index)
            moved = run.outcomes >= 0
            terrain.append(site.terrain[run.states[moved]])
            actions.append(run.actions[moved])
            outcomes.append(run.outcomes[moved])
            steps.append(np.flatnonzero(moved))
        rows.states = np.concatenate(terrain).astype(np.float64)[:, None]
        rows.controls = np.concatenate(actions).astype(np.float64)[:, None]
        rows.next_states = np.concatenate(outcomes).astype(np.float64)[:, None]
        rows.steps = np.concatenate(steps).astype(np.int64)
        rows.rounds = np.zeros(len(rows.steps), dtype=np.int64)
        rows.sources = np.zeros(len(rows.steps), dtype=np.int64)
        self.dataset = rows
        self.model.update(rows.states[:, 0], rows.controls[:, 0], rows.next_states[:, 0])

    def _learn_prior(self) -> None:
        data = self.dataset
        contexts, actions, outcomes = self.model.counts.shape
        self.model = OutcomeModel(contexts, actions, outcomes, prior=self.prior)
        self.model.update(data.states[:, 0], data.controls[:, 0], data.next_states[:, 0])

    def _probabilities(self) -> np.ndarray | None:
        """The model the plans use (None: the env's true one)."""
        return None if self.true_model else self.model.probabilities()

    # ------------------------------------------------------------------ the reduction
    def _plan_site(self, task: Any, index: int, weights: np.ndarray) -> np.ndarray:
        site = task.site(index)
        P = task.transition_matrix(self._probabilities(), index)
        _, policy = value_plan(P, site.features @ weights, task.horizon, task.terminal_cost(index))
        return policy

    def _training_plan(self, index: int) -> np.ndarray:
        """Training site ``index``'s plan under the current weights (solved once per solve)."""
        assert self.weights is not None
        if index not in self.plans:
            self.plans[index] = self._plan_site(self.task, index, self.weights)
        return self.plans[index]

    def _collect_round(self, target: int) -> CollectedRound:
        """Run the current plans on the training sites (round 1: after the first solve)."""
        if self.weights is None:
            self._solve()
        size = min(self.transitions_per_round, target - self.num_timesteps)
        rng = self._round_generator()
        env, task = self.env, self.task
        assert env is not None and self.weights is not None
        rows: dict[str, list[float]] = {"terrain": [], "action": [], "outcome": [], "step": []}
        while len(rows["step"]) < size:
            index = int(rng.integers(task.n_maps))
            env.reset(seed=int(rng.integers(2**31 - 1)), options={"map": index})
            plan = self._training_plan(index)
            for t in range(task.horizon):
                action = int(plan[t, task.state].argmax())
                _, _, terminated, truncated, info = env.step(action)
                for key, value in (("terrain", info["terrain"]), ("action", action),
                                   ("outcome", info["outcome"]), ("step", t)):  # fmt: skip
                    rows[key].append(value)
                if terminated or truncated or len(rows["step"]) >= size:
                    break
        new: Any = Transitions(1, 1)  # the model-based loop's rows are Transitions
        new.states = np.array(rows["terrain"], dtype=np.float64)[:, None]
        new.controls = np.array(rows["action"], dtype=np.float64)[:, None]
        new.next_states = np.array(rows["outcome"], dtype=np.float64)[:, None]
        new.steps = np.array(rows["step"], dtype=np.int64)
        new.rounds = np.full(len(new.steps), self._round, dtype=np.int64)
        new.sources = np.ones(len(new.steps), dtype=np.int64)
        self.num_timesteps += len(new)
        return CollectedRound(rows=new, completed=True, steps_collected=len(new))

    def _round_stats(self, collected: CollectedRound) -> dict[str, float]:
        return {"transitions": len(self.dataset)}

    def _update(self, new_indices: np.ndarray) -> dict[str, float]:
        """The model's online loss on the new transitions, then (if it learns) its update."""
        new = self.dataset.select(new_indices)
        args = (new.states[:, 0], new.controls[:, 0], new.next_states[:, 0])
        stats = {"online_loss": self.model.log_loss(*args)}
        if self.learns_model:
            self.model.update(*args)
        return stats

    def _problems(self) -> list[IOCProblem]:
        task, out = self.task, []
        for index in range(task.n_maps):
            runs = [run for run in self.demonstrations if run.map_index == index]
            if runs:
                out.append(
                    IOCProblem(
                        task.transition_matrix(self._probabilities(), index),
                        task.site(index).features,
                        np.stack([run.states for run in runs]),
                        np.stack([run.actions for run in runs]),
                        task.terminal_cost(index),
                    )
                )
        return out

    def _solve(self) -> dict[str, float]:
        """IOC in the current model (warm-started); the sites' plans follow its weights.

        A model that has not changed since the last solve (BatchIOC's and OracleIOC's after
        their first) keeps its weights: the same problem would be solved again.
        """
        counts = self.model.counts
        solved = self._solved_counts
        if self.weights is not None and solved is not None and np.array_equal(counts, solved):
            return {"feature_error": self._feature_error}
        problems = self._problems()
        solve = maxent_ioc_problems if self.solver == "maxent" else max_margin_planning_problems
        results = solve(problems, self.l2, initial_weights=self.weights)
        self.weights = results[0].weights
        self.plans = {}
        shares = np.array([len(p.states) for p in problems], dtype=np.float64)
        self._feature_error = float(np.average([r.feature_error for r in results], weights=shares))
        self._solved_counts = counts.copy()
        return {"feature_error": self._feature_error}

    def _cost_ratio(self, task: Any) -> float:
        assert self.weights is not None
        total = expert = 0.0
        for index in range(task.n_maps):
            site = task.site(index)
            P = task.transition_matrix(None, index)
            cost = site.features @ task.true_weights
            terminal = task.terminal_cost(index)
            if task is self.task:
                policy = self._training_plan(index)
            else:
                policy = self._plan_site(task, index, self.weights)
            total += policy_cost(P, cost, policy, terminal, site.start)
            expert += float(task.expert_value(index))
        return total / expert

    def _evaluate(self) -> dict[str, float]:
        """The true cost relative to the expert's, on training and new sites (exact)."""
        train = self._cost_ratio(self.task)
        test = self._cost_ratio(self.test_task)
        return {"eval_train_cost_ratio": train, "eval_test_cost_ratio": test,
                "eval_mean_reward": -train}  # fmt: skip

    def _snapshot_policy(self) -> np.ndarray | None:
        return None if self.weights is None else self.weights.copy()

    def _restore_policy(self, snapshot: np.ndarray) -> None:
        self.weights, self.plans = snapshot.copy(), {}

    def act(self, env: gym.Env[Any, Any]) -> int:
        """The current plan's action in a site env's current cell and step (after reset)."""
        if self.weights is None:
            raise ValueError(f"{type(self).__name__} has no cost yet: call learn() first.")
        task: Any = env.unwrapped
        plan = self._plan_site(task, task.map_index, self.weights)
        return int(plan[min(task.t, task.horizon - 1), task.state].argmax())

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:  # fmt: skip
        """Not available from an observation alone: the policy is a plan per site.

        Raises:
            ValueError: Always, naming :meth:`act`.
        """
        raise ValueError(
            f"{type(self).__name__}'s policy is a plan of each site, not a function of the "
            "observation: call trainer.act(env) with the site's env after its reset."
        )

    # ------------------------------------------------------------------ files
    def _config(self) -> dict[str, Any]:
        return {
            "policy": self.solver,
            "n_demonstrations": self.n_demonstrations,
            "transitions_per_round": self.transitions_per_round,
            "l2": self.l2,
            "prior": self.prior,
        }

    def _sections(self) -> Sections:
        sections: Sections = {"model": self.model.to_arrays()}
        if self.weights is not None:
            sections["weights"] = {"w": self.weights}
        if self.best.snapshot is not None:
            sections["best_weights"] = {"w": self.best.snapshot}
        return sections

    def _best_from_archive(self, sections: Sections) -> np.ndarray | None:
        best = sections.get("best_weights")
        return None if best is None else np.asarray(best["w"], dtype=np.float64)

    @classmethod
    def _from_archive(
        cls, config: dict[str, Any], sections: Sections, env: Any, **kwargs: Any
    ) -> IOCAlgorithm:
        settings = {key: config[key] for key in
                    ("n_demonstrations", "transitions_per_round", "l2", "prior", "return_best",
                     "seed")}  # fmt: skip
        settings.update(kwargs)
        trainer = cls(config["policy"], env, **settings)
        if env is not None:
            trainer.model = OutcomeModel.from_arrays(sections["model"])
        weights = sections.get("weights")
        trainer.weights = None if weights is None else np.asarray(weights["w"], dtype=np.float64)
        return trainer


class DAggerIOC(IOCAlgorithm):
    """DAgger for IOC with unknown dynamics (Algorithm 5.4): the model learns every round.

    Example:
        >>> from dagger_gym.trainers import DAggerIOC
        >>> model = DAggerIOC("maxent", "DaggerGym/Rover-v0").learn(4000)  # doctest: +SKIP
        >>> model.round_history[-1]["eval_test_cost_ratio"]  # doctest: +SKIP
    """


class BatchIOC(IOCAlgorithm):
    """IOC in the model of the demonstrations' transitions only (its rounds do not learn)."""

    learns_model = False


class OracleIOC(IOCAlgorithm):
    """IOC in the true model: the line of known dynamics."""

    learns_model = False
    true_model = True
