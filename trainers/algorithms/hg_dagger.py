"""HG-DAgger: human-gated DAgger (Kelly, Sidrane, Driggs-Campbell & Kochenderfer, ICRA 2019).

The learner drives; the expert watches and takes over when it judges the learner's behaviour
unsafe, and hands control back once it has recovered. Only the takeover states, labelled with
the expert's actions, are aggregated (Kelly et al., Algorithm 1): the expert is never asked to
label states it did not control, which a human cannot do reliably while the learner drives.

Who decides the takeover (the gate g(s)) is a design choice here:

- an expert that says so itself (:class:`~dagger_gym.experts.human.InterveningExpert`: the
  :class:`~dagger_gym.experts.HumanExpert` is ``intervening`` while the takeover key is held,
  read for the state it labelled last, which is the state the learner is about to act on);
- for any other expert, a discrepancy gate: the expert takes over where its action differs from
  the learner's by more than ``gate`` (the discrepancy rule of EnsembleDAgger, Menda et al.
  2019), so that the algorithm runs and is tested without a human;
- or any callable ``(observations, labels, learner_actions) -> mask``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from dagger_gym.experts.human import InterveningExpert
from dagger_gym.trainers.imitation.accounting import action_discrepancy
from dagger_gym.trainers.imitation.base import ImitationAlgorithm
from dagger_gym.trainers.loop.protocol import Rows

__all__ = ["Gate", "HGDAgger", "action_discrepancy"]

Gate = Callable[[Any, np.ndarray, np.ndarray], np.ndarray]
"""(observations, expert labels, learner actions) -> boolean mask of envs the expert takes."""


class HGDAgger(ImitationAlgorithm):
    """HG-DAgger (Kelly et al. 2019, Algorithm 1): aggregate only the expert's takeovers.

    Round 1 (``first_round="expert"``) is the initial behavioural cloning of Kelly et al.: the
    expert drives and every step is aggregated. In every later round the learner pi_hat_i drives,
    the gate decides at each step whether the expert takes over (its action is then executed and
    the (state, expert action) pair enters D), and the learner is refitted on D at the round's
    end. A round is ``steps_per_round`` env steps (Kelly et al.'s epoch of novice rollouts),
    extended until the expert has taken over at least once, since a round without a takeover has
    nothing to train on; ``learn``'s budget (env steps) still ends the last round.

    Logged per round, beside the base's: ``dagger/takeover_fraction`` (takeover steps / env
    steps in the round) and ``dagger/takeover_labels`` (how many pairs entered D).

    Args:
        policy: ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"``, ``"LinearPolicy"`` or a
            policy class.
        env: An env id, a Gymnasium env or a VecEnv.
        expert: The expert (default: the one dagger-gym ships for the task); a
            :class:`~dagger_gym.experts.HumanExpert` gates by its takeover key.
        gate: Who decides the takeover: None (the expert's own ``intervening`` if it has one,
            else the discrepancy gate at 0.5), a number (take over where
            :func:`action_discrepancy` exceeds it: 0.5 means any differing discrete action,
            or a gap of a quarter of a ``Box``'s range), ``"expert"`` (require an
            :class:`~dagger_gym.experts.human.InterveningExpert`), or a callable
            ``(observations, labels, learner_actions) -> bool mask``.
        first_round: ``"expert"`` (round 1 is behavioural cloning, the expert driving) or
            ``"learner"`` (gated from round 1, starting from the initial policy).
        **kwargs: See :class:`~dagger_gym.trainers.imitation.base.ImitationAlgorithm`.

    Example:
        >>> from dagger_gym.trainers import HGDAgger
        >>> model = HGDAgger("MlpPolicy", "CartPole-v1", steps_per_round=500).learn(2_000)
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        expert: Any = None,
        gate: float | str | Gate | None = None,
        first_round: str = "expert",
        **kwargs: Any,
    ) -> None:
        _check_gate(gate)
        if first_round not in ("expert", "learner"):
            raise ValueError(
                f"first_round must be 'expert' (behavioural cloning first) or 'learner', got "
                f"{first_round!r}."
            )
        self.gate = gate
        self.first_round = first_round
        self._takeover: np.ndarray | None = None
        self._round_steps = 0
        super().__init__(policy, env, expert, **kwargs)
        if self.gate == "expert" and self.expert is not None:  # refused now, not in round 2
            self._check_expert_gate(self.n_envs)

    def _check_expert_gate(self, n_envs: int) -> None:
        """An expert that gates by itself: it says when it takes over, watching one env."""
        if not isinstance(self.expert, InterveningExpert):
            raise ValueError(
                f"gate='expert' needs an expert that says when it takes over (an "
                f"'intervening' attribute, as HumanExpert has); {self.expert!r} does not: "
                "give gate a discrepancy threshold (a number) instead, or leave gate=None."
            )
        if n_envs != 1:
            raise ValueError(
                f"An expert that gates by itself (here {self.expert!r}) watches one env; "
                f"the training env has {n_envs}: use n_envs=1."
            )

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_takeover", "_round_steps"]

    @property
    def expert_drives_round(self) -> bool:
        """Whether the current round is the initial behavioural cloning (the expert drives)."""
        return self.first_round == "expert" and self._round <= 1

    def _takeover_mask(self, obs: Any, labels: np.ndarray, learner: np.ndarray) -> np.ndarray:
        gate = self.gate
        if callable(gate):
            return np.asarray(gate(obs, labels, learner), dtype=bool).reshape(len(labels))
        if gate == "expert" or (gate is None and isinstance(self.expert, InterveningExpert)):
            self._check_expert_gate(len(labels))
            assert isinstance(self.expert, InterveningExpert)
            return np.array([bool(self.expert.intervening)])
        threshold = 0.5 if gate is None else float(gate)
        return action_discrepancy(self.action_space, labels, learner) > threshold

    def _behaviour_actions(self, obs: Any, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.expert_drives_round:
            self._takeover = np.ones(len(labels), dtype=bool)
            return labels, self._takeover
        learner = self._learner_actions(obs)
        self._takeover = self._takeover_mask(obs, labels, learner)
        return self._mix(labels, learner, self._takeover), self._takeover

    def _record(self, obs: Any, labels: np.ndarray, keep: np.ndarray) -> Rows | None:
        assert self._takeover is not None  # the collector acts before it records
        return self._record_rows(obs, labels, keep & self._takeover)

    ends_rounds_itself = True  # a round lasts until its first takeover
    collects_remotely = False

    def _round_progress(self, recorded: int, steps_taken: int) -> int:
        self._round_steps = steps_taken
        if recorded == 0:  # no takeover yet: the round is not over
            return min(steps_taken, self.steps_per_round - 1)
        return steps_taken

    def _update_policy(self, new_indices: np.ndarray) -> dict[str, float]:
        stats = super()._update_policy(new_indices)
        steps = max(self._round_steps, 1)
        stats["takeover_labels"] = float(len(new_indices))
        stats["takeover_fraction"] = len(new_indices) / steps
        return stats


def _check_gate(gate: Any) -> None:
    if gate is None or gate == "expert" or callable(gate):
        return
    if isinstance(gate, bool) or not isinstance(gate, int | float) or not np.isfinite(gate):
        raise ValueError(
            f"gate must be None, 'expert', a discrepancy threshold (a number >= 0) or a "
            f"callable (observations, labels, learner_actions) -> mask; got {gate!r}."
        )
    if gate < 0:
        raise ValueError(f"gate (a discrepancy threshold) must be >= 0, got {gate}.")
