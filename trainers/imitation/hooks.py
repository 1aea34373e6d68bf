"""The hooks a trainer may override, with their defaults (docs/architecture.md).

:class:`~dagger_gym.trainers.imitation.base.ImitationAlgorithm` runs the round of Algorithm 4.1 and
calls these; an algorithm file (``dagger.py``, ``searn.py``, ...) overrides the few where its
algorithm differs and nothing else. Collection calls :meth:`RoundHooks._behaviour_actions` and
:meth:`RoundHooks._record` (which returns the rows it keeps) at every vectorised step (through the
:class:`~dagger_gym.trainers.collectors.local.RoundCollector`), the update calls
:meth:`RoundHooks._trained_module` and :meth:`RoundHooks._loss_fn`, and the loop asks
:meth:`RoundHooks._finished`. A hook reads the collector (``self.collector.labels``,
``episode_steps``, ``episode_ids``) and asks it to ``end_episode``; it never edits its fields.
"""

from __future__ import annotations

import copy
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from dagger_gym.data import AggregatedDataset
from dagger_gym.experts import Expert
from dagger_gym.policies.lean import predict_actions
from dagger_gym.trainers.collectors.local import RoundCollector
from dagger_gym.trainers.imitation.accounting import QueryAccount, action_discrepancy
from dagger_gym.trainers.loop.protocol import Rows, select_rows
from dagger_gym.wrappers import QueryExpert

__all__ = ["RoundHooks"]


class RoundHooks:
    """The overridable parts of a round; a mixin of ``ImitationAlgorithm``.

    The attributes below are the trainer's (set by ``ImitationAlgorithm`` and SB3).
    """

    policy: Any
    dataset: AggregatedDataset | None
    collector: RoundCollector | None
    observation_space: gym.Space[Any]
    action_space: gym.Space[Any]
    deterministic_collection: bool
    _round: int
    _rollout_stream: np.random.Generator | None = None
    """While a rollout runs from env j's state: env j's stream (its continuation draws)."""

    expert: Any
    n_envs: int
    disagreement_threshold: float = 0.5
    """Where :func:`action_discrepancy` counts as a real disagreement (the gate's precision)."""
    asks_on_demand: bool = False
    """Whether the expert is asked only where the trainer's gate fires (through
    ``collector.query``) rather than at every step (the robot-gated trainers)."""
    _account: QueryAccount | None = None
    _step_learner_actions: np.ndarray | None = None
    """The learner's actions at the step being recorded, where the behaviour hook computed
    them (the account reads them instead of a second forward pass)."""

    ends_rounds_itself: bool = False
    """Whether :meth:`_round_progress` decides when a round is over (forward training counts
    rows, HG-DAgger waits for a takeover) rather than the env steps taken."""
    collects_remotely: bool = True
    """Whether ``collector="ray"`` can collect this trainer's rounds: not if its rounds or
    episodes end as collection goes, which needs every env in one process."""
    replica_attributes: tuple[str, ...] = (
        "policy",
        "observation_space",
        "action_space",
        "deterministic_collection",
        "device",
        "seed",
        "verbose",
        "num_timesteps",
        "_round",
    )
    """What a Ray worker's replica of the trainer receives each round, besides its own envs,
    expert and collector: the attributes the collection hooks read. Each class lists its own;
    :meth:`replica_state` joins them over the class hierarchy (an allow-list: nothing else of
    the trainer, its dataset, learner or logs, leaves the driver)."""

    def replica_state(self) -> dict[str, Any]:
        """The attributes a collection replica needs this round (:attr:`replica_attributes`)."""
        names = {
            name
            for klass in type(self).__mro__
            for name in vars(klass).get("replica_attributes", ())
        }
        return {name: getattr(self, name) for name in sorted(names)}

    @classmethod
    def wrap_training_env(cls, env: gym.Env[Any, Any], expert: Expert) -> gym.Env[Any, Any]:
        """Wrap one env of a training VecEnv as this trainer needs it.

        Usable as ``make_vec_env(..., wrapper_class=Trainer.wrap_training_env)``: DAgger and
        BC add :class:`QueryExpert` (errors of the expert reach the trainer's process with
        their traceback); rollout-based trainers add state cloning too.

        Args:
            env: One env.
            expert: The expert that labels it.

        Returns:
            The wrapped env.
        """
        return QueryExpert(env, expert, defer_errors=True, on_demand=cls.asks_on_demand)

    def _trained_module(self) -> tuple[torch.nn.Module, torch.optim.Optimizer | None]:
        """The module (and its optimizer) the learner trains this round.

        The base trains the policy itself. Composite policies (a mixture, one policy per time
        step: :func:`~dagger_gym.policies.is_composite`) have no joint optimizer: their trainers
        return the component the round trains.
        """
        return self.policy, getattr(self.policy, "optimizer", None)

    def _loss_fn(self) -> Any:
        """The per-sample loss the learner minimises (None: the learner's default, NLL)."""
        return None

    def _make_dataset(self) -> AggregatedDataset:
        return AggregatedDataset(self.observation_space, self.action_space)

    def _before_learn(self, total_timesteps: int) -> None:
        """Called once ``learn`` knows its budget (trainers check or adapt their plans)."""

    def _finished(self) -> bool:
        """Whether the algorithm has no round left to run (forward training's last step)."""
        return False

    def _snapshot_policy(self) -> Any:
        """A copy of the current policy, to restore if it turns out the best round's."""
        return copy.deepcopy(self.policy.state_dict())

    def _restore_policy(self, snapshot: Any) -> None:
        self.policy.load_state_dict(snapshot)

    def _round_progress(self, recorded: int, steps_taken: int) -> int:
        """How much of the round is collected: env steps (forward training counts rows).

        Args:
            recorded: Rows the round has kept so far.
            steps_taken: Env steps the round has taken so far.
        """
        return steps_taken

    def _observe_step(self, step: Any) -> None:
        """Called with every vectorised step's results (ThriftyDAgger's critic learns from them)."""

    def _after_step(self) -> None:
        """Called after every vectorised step (forward training cuts episodes here)."""

    def _record(self, obs: Any, labels: np.ndarray, keep: np.ndarray) -> Rows | None:
        """The (observation, label) rows this step keeps (trainers may keep some, add costs).

        The rows are returned to the collector, and the round loop appends the round's rows
        to D once the round is complete.

        Args:
            obs: The observations the envs acted on.
            labels: The expert's labels of ``obs``.
            keep: The envs whose rows may be kept (all but on a round's last, partial step).
        """
        return self._record_rows(obs, labels, keep)

    def _record_rows(
        self, obs: Any, labels: np.ndarray, mask: np.ndarray, costs: np.ndarray | None = None
    ) -> Rows | None:
        """The rows of the envs ``mask`` selects (with their cost vectors, one per kept row)."""
        assert self.collector is not None
        learner, self._step_learner_actions = self._step_learner_actions, None
        if not mask.any():
            return None
        self._count_labels(labels, mask, learner)
        return {
            "observations": select_rows(obs, mask),  # a copy: the arrays outlive the step
            "actions": labels[mask],
            "episodes": self.collector.episode_ids[mask],
            "steps": self.collector.episode_steps[mask],
            "costs": costs,
        }

    @property
    def query_account(self) -> QueryAccount:
        """The account of the expert's labels and interventions (:mod:`.accounting`)."""
        if self._account is None:
            self._account = QueryAccount(self.n_envs)
        return self._account

    def _count_labels(
        self, labels: np.ndarray, mask: np.ndarray, learner: np.ndarray | None
    ) -> None:
        """Enter a step's kept labels in the account; charge an expert that has a price.

        The gate's precision is measured where the step's behaviour computed the learner's
        actions (``learner``), not where the expert drove alone.
        """
        collector = self.collector
        assert collector is not None
        if getattr(self, "n_envs", None) is None:  # a Ray worker's replica: the driver counts
            return
        account = self.query_account
        if len(mask) != account.n_envs:  # a Ray replica or a rollout: not this account's envs
            return
        starts = account.asked(mask, collector.episode_ids, collector.episode_steps)
        if starts.any() and learner is not None and len(learner) == len(mask):
            gap = action_discrepancy(self.action_space, labels[starts], learner[starts])
            account.note_precision(gap > self.disagreement_threshold)
        charge = getattr(self.expert, "charge", None)
        if charge is not None:
            charge(int(mask.sum()), int(starts.sum()))

    def _behaviour_actions(self, obs: Any, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Who acts during collection: returns the actions and a mask of expert actions.

        The base runs the learner alone; :class:`~dagger_gym.trainers.DAgger` mixes in the
        expert with probability beta_i, :class:`~dagger_gym.trainers.BC` runs the expert.
        """
        actions = self._learner_actions(obs)
        return actions, np.zeros(len(labels), dtype=bool)

    def _uniform(self, n: int) -> np.ndarray:
        """One uniform draw per row acted on, from the stream of the env the row belongs to.

        At a collection step the rows are the collector's envs; inside a rollout from env j's
        state (SEARN's continuation), the rollout copies, which all draw from env j's stream
        (:class:`~dagger_gym.trainers.collectors.draws.EnvDraws`).
        """
        if self._rollout_stream is not None:
            return self._rollout_stream.random(n)
        assert self.collector is not None
        draws = self.collector.draws
        if n != len(draws):
            raise ValueError(f"{n} rows to draw for, but the collector has {len(draws)} envs.")
        return draws.uniform()

    def _learner_actions(self, obs: Any) -> np.ndarray:
        # The lean path (straight to the network, no per-call checks) where it gives predict's
        # actions; predict itself otherwise (mixtures, stochastic collection, other policies).
        actions = predict_actions(self.policy, obs, deterministic=self.deterministic_collection)
        if self._rollout_stream is None:
            self._step_learner_actions = actions  # the account's gate precision reads them
        return actions

    def _mix(
        self, labels: np.ndarray, learner_actions: np.ndarray, use_expert: np.ndarray
    ) -> np.ndarray:
        mask = use_expert.reshape((-1,) + (1,) * (labels.ndim - 1))
        return np.where(mask, labels, learner_actions.astype(labels.dtype, copy=False))
