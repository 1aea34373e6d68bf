"""Optimistic exploration for system identification in finite MDPs (reference §5.1).

:class:`OptimisticSysID` is Algorithm 5.1 with Algorithm 5.2 as its planner, in the
average-cost form of UCRL2 (Jaksch, Ortner & Auer 2010): count transitions, build L1
confidence sets around the empirical model, plan the jointly optimal policy and model in the
set (optimistic value iteration), act greedily with that policy, repeat. No exploration
distribution nu is needed: optimism about rarely tried actions is the exploration.
"""

from __future__ import annotations

import math
import os
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from dagger_gym.control.mdp import (
    l1_confidence_radius,
    optimistic_relative_value_iteration,
    optimistic_value_iteration,
    relative_value_iteration,
    value_iteration,
)
from dagger_gym.experts.base import EnvExpert
from dagger_gym.sysid import Transitions, single_env
from dagger_gym.sysid.transitions import SOURCE_POLICY
from dagger_gym.trainers.files.archive import Sections
from dagger_gym.trainers.loop.protocol import CollectedRound
from dagger_gym.trainers.sysid.base import ModelBasedAlgorithm

__all__ = ["OptimisticSysID", "l1_confidence_radius"]  # the radius: dagger_gym.control.mdp

_PLANNING_ITERATIONS = 200_000


def _check_arguments(delta: float, replan: str | int, gamma: float | None, scale: float) -> None:
    if not 0.0 < delta < 1.0:
        raise ValueError(f"delta (the failure probability) must be in (0, 1); got {delta!r}.")
    if isinstance(replan, str):
        if replan not in ("doubling", "episode"):
            raise ValueError(f"replan must be 'doubling', 'episode' or an int; got {replan!r}.")
    elif isinstance(replan, bool) or not isinstance(replan, (int, np.integer)) or replan < 1:
        raise ValueError(f"replan as a number is the steps per round, an int >= 1; got {replan!r}.")
    if gamma is not None and not 0.0 <= gamma < 1.0:
        raise ValueError(f"gamma must be in [0, 1) or None (average cost); got {gamma!r}.")
    if not scale >= 0.0:
        raise ValueError(f"radius_scale must be >= 0; got {scale!r}.")


class OptimisticSysID(ModelBasedAlgorithm):
    """DAgger with optimistic exploration for system identification (Algorithms 5.1 and 5.2).

    Each round (an *epoch*): estimate ``P_hat(s, a, s') = n(s, a, s') / n(s, a)`` from every
    transition so far (uniform where unvisited), surround each row with the L1 ball of
    :func:`l1_confidence_radius` (times ``radius_scale``), solve for the optimistic policy and
    model (:func:`~dagger_gym.control.mdp.optimistic_relative_value_iteration`, UCRL2's
    extended value iteration to accuracy ``1 / sqrt(t)``; or the discounted version with
    ``gamma``), and run that policy greedily. Rounds end by UCRL2's doubling rule (a pair's
    visits in the round reach its visits before it), at each episode's end, or every
    ``replan`` steps (Algorithm 5.1's m samples per iteration).

    The cost function C is known, as in Algorithm 5.1 (``cost_matrix``, default the env's);
    only the transitions are learned. The env is treated as one continuing chain, which is what
    the average-cost regret is about: a time limit is not a terminal state, so at a truncation
    the wrappers are reset and the env is put back in the state it reached (its
    ``get_state``/``set_state``; without them the chain restarts from a reset); a terminal
    state's transition is the reset that follows it (taken with the policy's action there, at
    the terminal state's cost), as the tabular envs' ``transition_matrix`` models it. One such
    reset counts as a step.

    Logged per round in ``round_history``: ``round``, ``timesteps``, ``round_steps``,
    ``average_cost`` (mean expected cost ``C(s_t, a_t)`` so far), ``regret``
    (``sum_t C(s_t, a_t) - t g*`` against the optimal average cost g*; NaN if unknown) and
    ``optimistic_average_cost`` (the plan's lower bound on g*, from which Theorem 5.1's
    epsilon_oc-lb is measured; NaN when discounted). ``step_costs`` holds every step's expected
    cost and ``visited`` every step's (state, action).

    The round loop is the library's one loop (:class:`~dagger_gym.trainers.sysid.base.
    ModelBasedAlgorithm`): an epoch is a round; the aggregated dataset D holds every transition
    (state, action, next state; :attr:`dataset`), from which the counts are the model; ``save``,
    ``load``, ``checkpoint_dir`` and ``resume`` keep every transition. A resumed run starts a
    new chain from a reset (the env's state is not in the file); the counts, the costs and the
    regret go on. There is no test of a round's policy (the regret is the measure), so the
    last plan is the one returned.

    Args:
        env: A Gymnasium env or id with Discrete observations (the state) and Discrete actions.
        delta: Failure probability of the confidence sets.
        replan: ``"doubling"`` (UCRL2), ``"episode"``, or an int m (steps per round).
        gamma: None for the average-cost criterion, else the discount of the plan.
        radius_scale: Multiplies the radii; below 1 explores less and loses the guarantee.
        cost_matrix: Known expected costs C (S, A); default ``env.unwrapped.cost_matrix``.
        optimal_average_cost: g* for the regret; default ``env.unwrapped.optimal_average_cost``.
        checkpoint_dir: If set, ``model.zip`` and ``dataset.npz`` are written there each round.
        verbose: 0 silent, 1 a line per round.
        seed: Seed of the env.
        expert: Accepted for the library's run builder (``dagger-gym train``), which passes the
            env's own expert; it is not used.
    """

    log_prefix: ClassVar[str] = "optimistic"
    learning_curve_metric: ClassVar[str] = "optimistic/regret"
    takes_policy: ClassVar[bool] = False  # OptimisticSysID(env, ...): no model class to choose

    def __init__(
        self,
        env: gym.Env[Any, Any] | str,
        delta: float = 0.05,
        replan: str | int = "doubling",
        gamma: float | None = None,
        radius_scale: float = 1.0,
        cost_matrix: np.ndarray | None = None,
        optimal_average_cost: float | None = None,
        checkpoint_dir: str | os.PathLike[str] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        expert: Any = None,
    ) -> None:
        _check_arguments(delta, replan, gamma, radius_scale)
        self._init_archived(False, checkpoint_dir, verbose, seed)
        self.env = self._make_env(env)
        if expert is not None and expert != "env" and not isinstance(expert, EnvExpert):
            raise ValueError(
                "OptimisticSysID learns from its own exploration, with no expert (Algorithm "
                f"5.1): pass expert=None, not {type(expert).__name__}."
            )
        self.n_states = int(self.env.observation_space.n)  # type: ignore[attr-defined]
        self.n_actions = int(self.env.action_space.n)  # type: ignore[attr-defined]
        self.cost_matrix = self._known_costs(cost_matrix)
        if optimal_average_cost is None:
            optimal_average_cost = getattr(self.env.unwrapped, "optimal_average_cost", math.nan)
        self.optimal_average_cost = float(optimal_average_cost)  # type: ignore[arg-type]
        self.delta, self.replan, self.gamma, self.radius_scale = delta, replan, gamma, radius_scale
        self.n_eval_episodes = 0
        self.counts = np.zeros((self.n_states, self.n_actions, self.n_states), dtype=np.int64)
        self.dataset = Transitions(1, 1)
        self._cumulative_cost = 0.0
        self._state: int | None = None
        self.policy, self.optimistic_model, self._optimistic_gain = self._plan()

    @staticmethod
    def _make_env(env: Any) -> gym.Env[Any, Any]:
        if isinstance(env, str):
            import dagger_gym.envs  # noqa: F401  (registers the DaggerGym/ ids)
            from dagger_gym.envs.mdp import registration

            registration.register()  # the finite MDPs, whichever families are listed
        env = single_env(env, {})
        spaces = (env.observation_space, env.action_space)
        if not all(isinstance(space, gym.spaces.Discrete) for space in spaces):
            raise TypeError(
                "OptimisticSysID learns a finite MDP: it needs Discrete observations (the state "
                f"index) and Discrete actions; got {spaces[0]} and {spaces[1]}."
            )
        return env

    def _known_costs(self, cost_matrix: np.ndarray | None) -> np.ndarray:
        if cost_matrix is None:
            cost_matrix = getattr(self.env.unwrapped, "cost_matrix", None)
            if cost_matrix is None:
                raise ValueError(
                    "Algorithm 5.1 takes the cost function as known: pass cost_matrix= (S, A) "
                    "or use an env with a cost_matrix attribute (e.g. DaggerGym/RiverSwim-v0)."
                )
        costs = np.asarray(cost_matrix, dtype=np.float64)
        if costs.shape != (self.n_states, self.n_actions) or not np.all(np.isfinite(costs)):
            raise ValueError(
                "cost_matrix must be finite with shape (S, A) = "
                f"{(self.n_states, self.n_actions)}; got {costs.shape}."
            )
        return costs

    def empirical_model(self) -> tuple[np.ndarray, np.ndarray]:
        """The empirical model P_hat (S, A, S), uniform in unvisited rows, and the visits (S, A)."""
        visits = self.counts.sum(axis=2)
        uniform = np.full(self.counts.shape, 1.0 / self.n_states)
        with np.errstate(invalid="ignore", divide="ignore"):
            P_hat = np.where(visits[..., None] > 0, self.counts / visits[..., None], uniform)
        return P_hat, visits

    def certainty_equivalent_policy(self) -> np.ndarray:
        """The optimal policy of the empirical model itself, without optimism, (S,).

        The controller system identification deploys once exploration is over: optimal control
        solved in the learned model (§4.3).
        """
        P_hat, _ = self.empirical_model()
        if self.gamma is not None:
            return value_iteration(P_hat, self.cost_matrix, gamma=self.gamma, tol=1e-8)[1]
        return relative_value_iteration(
            P_hat, self.cost_matrix, tol=1e-8, max_iterations=_PLANNING_ITERATIONS
        )[2]

    def _plan(self) -> tuple[np.ndarray, np.ndarray, float]:
        P_hat, visits = self.empirical_model()
        radius = self.radius_scale * l1_confidence_radius(
            visits, self.n_states, self.n_actions, self.num_timesteps, self.delta
        )
        if self.gamma is not None:
            _, policy, model = optimistic_value_iteration(
                P_hat,
                self.cost_matrix,
                radius,
                self.gamma,
                tol=1e-8,
                max_iterations=_PLANNING_ITERATIONS,
            )
            return policy, model, math.nan
        tolerance = 1.0 / math.sqrt(max(self.num_timesteps, 1))  # UCRL2's accuracy
        gain, _, policy, model = optimistic_relative_value_iteration(
            P_hat, self.cost_matrix, radius, tol=tolerance, max_iterations=_PLANNING_ITERATIONS
        )
        return policy, model, gain

    def predict(
        self,
        observation: int | np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """The greedy action of the current optimistic policy (SB3's signature; always greedy).

        Raises:
            ValueError: For an observation that is not a state index.
        """
        states = np.asarray(observation)
        if not np.issubdtype(states.dtype, np.integer) or np.any(
            (states < 0) | (states >= self.n_states)
        ):
            raise ValueError(f"observation must be state indices in [0, {self.n_states}).")
        return self.policy[states], None

    @property
    def step_costs(self) -> list[float]:
        """Every step's expected cost ``C(s_t, a_t)``, in order."""
        states, actions = self._visits()
        return [float(cost) for cost in self.cost_matrix[states, actions]]

    @property
    def visited(self) -> list[tuple[int, int]]:
        """Every step's (state, action), in order."""
        states, actions = self._visits()
        return list(zip(states.tolist(), actions.tolist(), strict=True))

    def _visits(self) -> tuple[np.ndarray, np.ndarray]:
        return (
            self.dataset.states[:, 0].astype(np.int64),
            self.dataset.controls[:, 0].astype(np.int64),
        )

    # ------------------------------------------------------------------ a round (an epoch)
    def _continue_after_truncation(self, state: int) -> int:
        unwrapped = self.env.unwrapped
        if not hasattr(unwrapped, "get_state"):
            return int(self.env.reset()[0])
        snapshot = unwrapped.get_state()
        self.env.reset()
        unwrapped.set_state(snapshot)
        return state

    def _step(self, state: int, rows: list[tuple[int, int, int]]) -> tuple[int, bool]:
        """One step of the chain: returns the next state and whether an episode ended."""
        action = int(self.policy[state])
        next_state, _, terminated, truncated, _ = self.env.step(action)
        rows.append((state, action, int(next_state)))
        if terminated:
            reset_state = int(self.env.reset()[0])
            rows.append((int(next_state), int(self.policy[next_state]), reset_state))
            return reset_state, True
        if truncated:
            return self._continue_after_truncation(int(next_state)), True
        return int(next_state), False

    def _start_chain(self) -> int:
        """The chain's first state: the seeded reset (a resumed run: a reset of its round)."""
        if self._round <= 1:
            self.env.action_space.seed(self.seed)
            return int(self.env.reset(seed=self.seed)[0])
        return int(self.env.reset(seed=int(self._round_generator().integers(2**31 - 1)))[0])

    def _collect_round(self, target: int) -> CollectedRound:
        """Run the current policy until the round's end rule or the budget (Algorithm 5.1)."""
        if self._state is None:
            self._state = self._start_chain()
        visits_before = self.counts.sum(axis=2)
        round_visits = np.zeros_like(visits_before)
        rows: list[tuple[int, int, int]] = []
        first_step = self.num_timesteps
        while first_step + len(rows) < target:
            state, action = self._state, int(self.policy[self._state])
            self._state, episode_ended = self._step(state, rows)
            round_visits[state, action] += 1
            if self.replan == "doubling":
                if round_visits[state, action] >= max(1, visits_before[state, action]):
                    break
            elif self.replan == "episode":
                if episode_ended:
                    break
            elif len(rows) >= self.replan:
                break
        self.num_timesteps += len(rows)
        chain = np.asarray(rows, dtype=np.float64).reshape(-1, 3)
        new = Transitions(1, 1)
        new.states, new.controls, new.next_states = chain[:, :1], chain[:, 1:2], chain[:, 2:]
        new.steps = np.arange(first_step, first_step + len(rows), dtype=np.int64)
        new.rounds = np.full(len(rows), self._round, dtype=np.int64)
        new.sources = np.full(len(rows), SOURCE_POLICY, dtype=np.int64)
        return CollectedRound(
            rows=new,
            completed=True,
            steps_collected=len(rows),
            extras={"round_steps": float(len(rows))},
        )

    def _learn_prior(self) -> None:
        """Count the loaded transitions (their costs are not this trainer's: regret is its own)."""
        data = self.dataset
        index = tuple(
            c[:, 0].astype(np.int64) for c in (data.states, data.controls, data.next_states)
        )
        if any(((i < 0) | (i >= n)).any() for i, n in zip(index, self.counts.shape, strict=True)):
            raise ValueError(
                f"The dataset holds states or actions outside this MDP's {self.counts.shape[0]} "
                f"states and {self.counts.shape[1]} actions: pass the dataset of this task."
            )
        np.add.at(self.counts, index, 1)

    def _update(self, new_indices: np.ndarray) -> dict[str, float]:
        """Count the round's transitions (the model is the counts) and its costs."""
        new = self.dataset.select(new_indices)
        states, actions, next_states = (
            column[:, 0].astype(np.int64) for column in (new.states, new.controls, new.next_states)
        )
        np.add.at(self.counts, (states, actions, next_states), 1)
        self._cumulative_cost += float(self.cost_matrix[states, actions].sum())
        t = self.num_timesteps
        return {
            "average_cost": self._cumulative_cost / t,
            "regret": self._cumulative_cost - t * self.optimal_average_cost,
            "optimistic_average_cost": self._optimistic_gain,  # the plan this round ran
        }

    def _solve(self) -> dict[str, float]:
        """The next round's optimistic policy and model (Algorithm 5.2)."""
        self.policy, self.optimistic_model, self._optimistic_gain = self._plan()
        return {}

    def _evaluate(self) -> None:
        return None  # the regret is the measure; the last plan is returned

    def _snapshot_policy(self) -> np.ndarray:
        return np.array(self.policy)

    def _restore_policy(self, snapshot: np.ndarray) -> None:
        self.policy = snapshot

    # ------------------------------------------------------------------ files
    def _config(self) -> dict[str, Any]:
        return {
            "delta": self.delta,
            "replan": self.replan,
            "gamma": self.gamma,
            "radius_scale": self.radius_scale,
            "optimal_average_cost": self.optimal_average_cost,
            "cumulative_cost": self._cumulative_cost,
            "optimistic_gain": self._optimistic_gain,
        }

    def _sections(self) -> Sections:
        return {
            "model": {"counts": self.counts, "cost_matrix": self.cost_matrix},
            "policy": {"actions": np.asarray(self.policy), "model": self.optimistic_model},
        }

    @classmethod
    def _from_archive(
        cls,
        config: dict[str, Any],
        sections: Sections,
        env: Any,
        **kwargs: Any,
    ) -> OptimisticSysID:
        if env is None:
            raise ValueError(
                "OptimisticSysID.load needs the env (the finite MDP it learned): pass env=."
            )
        settings = {
            key: config[key]
            for key in ("delta", "replan", "gamma", "radius_scale", "optimal_average_cost", "seed")
        }
        settings.update(kwargs)
        trainer = cls(env, cost_matrix=sections["model"]["cost_matrix"], **settings)
        counts = np.asarray(sections["model"]["counts"], dtype=np.int64)
        if counts.shape != trainer.counts.shape:
            raise ValueError(
                f"the file's counts have the shape {counts.shape}; this env's MDP has "
                f"{trainer.counts.shape}: pass the env the trainer learned."
            )
        trainer.counts = counts
        trainer.policy = np.asarray(sections["policy"]["actions"], dtype=np.int64)
        trainer.optimistic_model = np.asarray(sections["policy"]["model"])
        trainer._cumulative_cost = float(config["cumulative_cost"])
        trainer._optimistic_gain = float(config["optimistic_gain"])
        return trainer
