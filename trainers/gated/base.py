"""Robot-gated DAgger: the learner drives and asks the expert only where its gate fires.

DAgger asks the expert to label every state the learner visits; HG-DAgger asks a person to watch
every step and decide when to take over. Robot-gated variants put the decision in the learner:
a gate computed from the learner's own models (a classifier of where it errs, the disagreement
of an ensemble, a critic of risk) fires, the expert takes control and labels the states it
controls, and control is handed back by a rule (at once, or once the learner would act as the
expert does). The expert is asked for nothing else: the training envs label on demand
(:class:`~dagger_gym.wrappers.QueryExpert` with ``on_demand=True``), so that a person or a slow
planner is only bothered where it matters. What the expert was asked is in the round log
(:mod:`~dagger_gym.trainers.imitation.accounting`: labels, interventions and their length, the
gate's precision, and per reason the gate's firings).

Round 1 is the expert's (``first_round="expert"``: behavioural cloning of the demonstrations the
methods start from); later rounds run the loop of Algorithm 4.1 with the gated behaviour, and
only the states the expert controlled enter D. A round is ``steps_per_round`` env steps; one in
which the gate never fired is still a round (evaluated and logged, the policy unchanged). The
gates' models are refitted at each round's
end after the policy (:meth:`GatedDAgger._fit_gate`). With a :class:`~dagger_gym.experts.
HumanExpert`, the window says when the learner asks for help and why (``takeover_reason``).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from dagger_gym.trainers.collectors.local import RoundCollector
from dagger_gym.trainers.imitation.accounting import action_discrepancy
from dagger_gym.trainers.imitation.base import ImitationAlgorithm
from dagger_gym.trainers.loop.protocol import Rows

__all__ = ["GatedDAgger"]


class GatedDAgger(ImitationAlgorithm):
    """The base of the robot-gated trainers: on-demand labels, interventions, hand-back.

    A subclass defines :meth:`_gate` (why the expert should take over, per env) and may
    override :meth:`_hand_back` (default: once the learner's action is within ``hand_back``
    of the expert's) and :meth:`_fit_gate` (its models, after each update).

    Args:
        policy: The policy (see :class:`~dagger_gym.trainers.imitation.base.
            ImitationAlgorithm`).
        env: An env id, a Gymnasium env or a VecEnv.
        expert: The expert (default: the one dagger-gym ships for the task).
        first_round: ``"expert"`` (round 1: the expert drives and labels every step) or
            ``"learner"`` (gated from round 1).
        hand_back: Control returns to the learner once :func:`~dagger_gym.trainers.imitation.
            accounting.action_discrepancy` between its action and the expert's is at most
            this (LazyDAgger's and ThriftyDAgger's hysteresis); ``None``: after every step
            (the gate decides afresh at each step, SafeDAgger's rule).
        disagreement_threshold: Where a discrepancy counts as a real disagreement (the gate's
            precision in the log; the safety classifiers' target).
        **kwargs: See :class:`~dagger_gym.trainers.imitation.base.ImitationAlgorithm`
            (``label_budget`` bounds labels or interventions).
    """

    asks_on_demand = True
    collects_remotely = False  # the gate and the interventions are followed step by step
    keeps_empty_rounds = True  # a round where the gate never fired is still a round
    gate_reasons: ClassVar[tuple[str, ...]] = ()
    """The names of the gate's reasons (``"novelty"``, ``"risk"``, ``"safety"``)."""

    def __init__(
        self,
        policy: Any,
        env: Any,
        expert: Any = None,
        first_round: str = "expert",
        hand_back: float | None = 0.1,
        disagreement_threshold: float = 0.5,
        **kwargs: Any,
    ) -> None:
        if first_round not in ("expert", "learner"):
            raise ValueError(
                f"first_round must be 'expert' (behavioural cloning first) or 'learner', got "
                f"{first_round!r}."
            )
        for name, value in (
            ("hand_back", hand_back),
            ("disagreement_threshold", disagreement_threshold),
        ):
            if value is not None and not (isinstance(value, int | float) and value >= 0):
                raise ValueError(f"{name} must be a number >= 0, got {value!r}.")
        self.first_round = first_round
        self.hand_back = hand_back
        self.disagreement_threshold = float(disagreement_threshold)
        self._in_control: np.ndarray | None = None
        self._asked: np.ndarray | None = None
        self._step_labels: np.ndarray | None = None
        super().__init__(policy, env, expert, **kwargs)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_in_control", "_asked", "_step_labels"]

    @property
    def expert_drives_round(self) -> bool:
        """Whether the current round is the initial behavioural cloning (the expert drives)."""
        return self.first_round == "expert" and self._round <= 1

    # ------------------------------------------------------------------ what subclasses define
    def _gate(self, obs: Any, learner: np.ndarray) -> dict[str, np.ndarray]:
        """Per reason, the envs where the expert should take over (before asking it)."""
        raise NotImplementedError

    def _gate_ready(self) -> bool:
        """Whether the gate's models can decide (SafeDAgger's classifier needs a first fit).

        Until then a round is DAgger's: the learner drives and every state is labelled, which
        is the data the gate learns where the learner errs from.
        """
        return True

    def _hand_back(self, obs: Any, labels: np.ndarray, learner: np.ndarray) -> np.ndarray:
        """Per env the expert controls, whether control returns to the learner after this step."""
        if self.hand_back is None:
            return np.ones(len(labels), dtype=bool)
        return action_discrepancy(self.action_space, labels, learner) <= self.hand_back

    def _before_update(self, new_indices: np.ndarray) -> dict[str, float]:
        """Measure the round's new rows with the policy that collected them (before its refit)."""
        return {}

    def _fit_gate(self, new_indices: np.ndarray) -> dict[str, float]:
        """Refit the gate's models after the policy's update; their statistics."""
        return {}

    # ------------------------------------------------------------------ the gated step
    def _local_collector(self) -> RoundCollector:
        """The local collector (gated trainers collect in this process: ``collects_remotely``)."""
        collector = self.collector
        assert isinstance(collector, RoundCollector)
        return collector

    def _behaviour_actions(self, obs: Any, labels: Any) -> tuple[np.ndarray, np.ndarray]:
        collector = self._local_collector()
        may_ask = collector.may_ask
        n = len(may_ask)
        learner = self._learner_actions(obs)
        if self._in_control is None or len(self._in_control) != n:
            self._in_control = np.zeros(n, dtype=bool)
        in_control = self._in_control & (collector.episode_steps > 0) & may_ask
        if self.expert_drives_round:
            asked = may_ask.copy()
        elif not self._gate_ready():  # the gate cannot tell yet: label the learner's states
            self._asked = may_ask.copy()
            self._step_labels = self._query(self._asked, learner)
            self._in_control = np.zeros(n, dtype=bool)
            return learner, np.zeros(n, dtype=bool)
        else:
            reasons = self._gate(obs, learner)
            fired = np.zeros(n, dtype=bool)
            for mask in reasons.values():
                fired |= mask
            starts = self._allowed_starts(fired & ~in_control & may_ask)
            self.query_account.note_reasons(
                {name: int(np.sum(mask & starts)) for name, mask in reasons.items()}
            )
            self._tell_expert(reasons, starts, in_control)
            asked = in_control | starts
        step_labels = self._query(asked, learner)
        self._asked = asked
        self._step_labels = step_labels
        handed_back = self._hand_back(obs, step_labels, learner)
        self._in_control = asked & ~handed_back
        return self._mix(step_labels, learner, asked), asked

    def _allowed_starts(self, starts: np.ndarray) -> np.ndarray:
        """The new interventions an interventions budget still allows (the first envs')."""
        left = self.query_account.starts_left(self._budget)
        if np.isinf(left) or starts.sum() <= left:
            return starts
        allowed = starts.copy()
        allowed[np.flatnonzero(starts)[int(left) :]] = False
        return allowed

    def _query(self, asked: np.ndarray, learner: np.ndarray) -> np.ndarray:
        """The expert's labels where asked; the learner's actions (unused) elsewhere."""
        labels = self._local_collector().query(asked)
        if not asked.any():
            return np.asarray(learner)
        step_labels = np.zeros((len(asked), *labels.shape[1:]), dtype=labels.dtype)
        step_labels[~asked] = (
            np.asarray(learner)[~asked].astype(labels.dtype).reshape(step_labels[~asked].shape)
        )
        step_labels[asked] = labels
        return step_labels

    def _tell_expert(
        self, reasons: dict[str, np.ndarray], starts: np.ndarray, in_control: np.ndarray
    ) -> None:
        """Tell an expert that shows why it is asked (the human's window) the reason."""
        if not hasattr(self.expert, "takeover_reason"):
            return
        if starts.any():
            fired = [name for name, mask in reasons.items() if np.any(mask & starts)]
            self.expert.takeover_reason = " + ".join(fired)
        elif not in_control.any():
            self.expert.takeover_reason = None

    def _record(self, obs: Any, labels: Any, keep: np.ndarray) -> Rows | None:
        assert self._asked is not None and self._step_labels is not None
        return self._record_rows(obs, self._step_labels, keep & self._asked)

    def _update_policy(self, new_indices: np.ndarray) -> dict[str, float]:
        if not len(new_indices):  # the gate never fired: the policy stays, the gate adapts
            return self._fit_gate(new_indices)
        before = self._before_update(new_indices)
        stats = super()._update_policy(new_indices)
        stats.update(before)
        stats.update(self._fit_gate(new_indices))
        return stats
