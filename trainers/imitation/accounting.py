"""What the expert was asked: labels, interventions, the gate's precision, a label budget.

Interactive imitation is paid for in the expert's attention, not in env steps: a person (the
reference's kart driver, §5.1; its pilots, §5.5) or a slow planner labels, and each time the
expert is called back to the task (a *context switch*) costs more than one label. Every imitation
trainer keeps the same account of a round, so that DAgger, HG-DAgger and the robot-gated
trainers are compared on the expert's effort rather than on rounds:

- **labels**: rows the expert labelled and the round kept (DAgger: every visited state; HG-DAgger
  and the gated trainers: the states the expert controlled);
- **interventions**: maximal runs of consecutive labelled steps of one env in one episode (each
  is one context switch; DAgger's expert watches a whole episode, one run per episode);
- **intervention length**: labels / interventions;
- **gate precision**: at the first step of each intervention, whether the learner's action was
  really far from the expert's (:func:`action_discrepancy` above the trainer's
  ``disagreement_threshold``): how often asking found a real disagreement.

:class:`LabelBudget` bounds labels or interventions, per round or in total; the trainers ask
:class:`QueryAccount` what is left.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["LabelBudget", "QueryAccount", "action_discrepancy"]

_PER = ("run", "round")
_BUDGET_TEXT = re.compile(r"^\s*(labels|interventions)\s*[:=]\s*(\d+)\s*(?:/\s*(run|round))?\s*$")
_FORMS = (
    "an int (labels in the run), 'labels:N', 'interventions:N' (optionally '/round'), or a "
    "dict {'labels': N, 'interventions': M, 'per': 'run' | 'round'}"
)


def action_discrepancy(
    space: gym.Space[Any], labels: np.ndarray, learner_actions: np.ndarray
) -> np.ndarray:
    """How far the learner's action is from the expert's, per env.

    ``Box``: the largest difference over the action's dimensions, in units of half the range
    (``(high - low) / 2``; 1 where a bound is infinite), so 2 is "from one bound to the other".
    Discrete spaces: the number of components that differ (0 or 1 for ``Discrete``).
    """
    labels = np.asarray(labels)
    learner = np.asarray(learner_actions).reshape(labels.shape)
    if isinstance(space, gym.spaces.Box):
        half_range = (space.high - space.low) / 2.0
        half_range = np.where(np.isfinite(half_range) & (half_range > 0), half_range, 1.0)
        gap = np.abs(labels.astype(np.float64) - learner) / half_range
        return gap.reshape(len(labels), -1).max(axis=1)
    return (labels != learner).reshape(len(labels), -1).sum(axis=1).astype(np.float64)


@dataclass(frozen=True)
class LabelBudget:
    """How much the expert may be asked: labels and/or interventions, per round or in total.

    Honoured by every imitation trainer: the expert is never asked past it. A spent budget ends
    the round (``per="round"``) or the run (``per="run"``: the round in progress is finished,
    updated and evaluated, and ``learn`` returns). An interventions budget lets an intervention
    in progress run to its end and starts no new one.

    Attributes:
        labels: Labels allowed (None: no bound).
        interventions: Interventions (context switches) allowed (None: no bound).
        per: ``"run"`` (in total, across ``learn`` calls) or ``"round"``.
    """

    labels: int | None = None
    interventions: int | None = None
    per: str = "run"

    def __post_init__(self) -> None:
        if self.per not in _PER:
            raise ValueError(f"label_budget's per must be 'run' or 'round', got {self.per!r}.")
        for name in ("labels", "interventions"):
            value = getattr(self, name)
            if value is not None and (
                isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1
            ):
                raise ValueError(
                    f"label_budget's {name} must be a whole number >= 1 (or None), got {value!r}."
                )
        if self.labels is None and self.interventions is None:
            raise ValueError(f"label_budget bounds nothing: give {_FORMS}.")

    @classmethod
    def parse(cls, value: Any) -> LabelBudget | None:
        """A budget from what a user writes (None: no budget).

        Args:
            value: None, an int (labels in the run), ``"labels:500"``,
                ``"interventions:20/round"``, a dict with ``labels``, ``interventions`` and
                ``per``, or a :class:`LabelBudget`.

        Raises:
            ValueError: For anything else, naming the forms accepted.
        """
        if value is None or isinstance(value, LabelBudget):
            return value
        if isinstance(value, int | np.integer) and not isinstance(value, bool):
            return cls(labels=int(value))
        if isinstance(value, str):
            match = _BUDGET_TEXT.match(value)
            if match is None:
                raise ValueError(f"label_budget {value!r} is not understood: give {_FORMS}.")
            unit, amount, per = match.groups()
            return cls(**{unit: int(amount)}, per=per or "run")
        if isinstance(value, dict):
            unknown = set(value) - {"labels", "interventions", "per"}
            if unknown:
                raise ValueError(f"label_budget has unknown keys {sorted(unknown)}: give {_FORMS}.")
            return cls(
                labels=value.get("labels"),
                interventions=value.get("interventions"),
                per=value.get("per", "run"),
            )
        raise ValueError(f"label_budget {value!r} is not understood: give {_FORMS}.")


class QueryAccount:
    """The account of a run's expert queries, step by step (see the module docstring).

    Args:
        n_envs: Envs of the training VecEnv.
    """

    def __init__(self, n_envs: int) -> None:
        self.n_envs = n_envs
        self.labels_total = 0
        self.interventions_total = 0
        self._last = np.full((n_envs, 2), -2, dtype=np.int64)
        """Per env: (episode id, step) of its last labelled step."""
        self.start_round()

    def start_round(self) -> None:
        """Zero the round's counters (the totals carry on)."""
        self.labels = 0
        self.interventions = 0
        self.gate_checked = 0
        self.gate_hits = 0
        self.reasons: dict[str, int] = {}

    def ongoing(self, episode_ids: np.ndarray, episode_steps: np.ndarray) -> np.ndarray:
        """Which envs are in an intervention: labelled at the previous step of this episode."""
        return (self._last[:, 0] == episode_ids) & (self._last[:, 1] == episode_steps - 1)

    def asked(
        self, mask: np.ndarray, episode_ids: np.ndarray, episode_steps: np.ndarray
    ) -> np.ndarray:
        """Count the labels of one step (the envs ``mask`` selects); returns the new runs.

        Args:
            mask: The envs whose label the step kept.
            episode_ids: The envs' episode ids.
            episode_steps: The envs' steps in their episodes.

        Returns:
            The mask of envs whose intervention starts at this step.
        """
        mask = np.asarray(mask, dtype=bool)
        starts = mask & ~self.ongoing(episode_ids, episode_steps)
        self._last[mask, 0] = episode_ids[mask]
        self._last[mask, 1] = episode_steps[mask]
        n_labels, n_starts = int(mask.sum()), int(starts.sum())
        self.labels += n_labels
        self.labels_total += n_labels
        self.interventions += n_starts
        self.interventions_total += n_starts
        return starts

    def note_precision(self, disagreed: np.ndarray) -> None:
        """Count, for the interventions a step started, whether each found a disagreement."""
        self.gate_checked += len(disagreed)
        self.gate_hits += int(np.sum(disagreed))

    def add_rows(self, episodes: np.ndarray, steps: np.ndarray) -> None:
        """Count a round from its rows alone (collected elsewhere: on Ray).

        A row starts an intervention unless the row before it in its episode is its
        episode's previous step.
        """
        episodes = np.asarray(episodes, dtype=np.int64)
        steps = np.asarray(steps, dtype=np.int64)
        order = np.lexsort((steps, episodes))
        episodes, steps = episodes[order], steps[order]
        follows = np.zeros(len(steps), dtype=bool)
        follows[1:] = (episodes[1:] == episodes[:-1]) & (steps[1:] == steps[:-1] + 1)
        n_starts = int(np.sum(~follows))
        self.labels += len(steps)
        self.labels_total += len(steps)
        self.interventions += n_starts
        self.interventions_total += n_starts

    def note_reasons(self, reasons: dict[str, int]) -> None:
        """Count why a gate fired (``{"novelty": 2, "risk": 1}``) at this step."""
        for name, count in reasons.items():
            if count:
                self.reasons[name] = self.reasons.get(name, 0) + int(count)

    def labels_left(self, budget: LabelBudget | None, ongoing: bool) -> float:
        """Labels the expert may still give (``inf`` without a bound).

        An interventions budget that is spent leaves 0 once no intervention is in progress
        (``ongoing``), and leaves the labels of the interventions in progress otherwise.
        """
        if budget is None:
            return math.inf
        per_round = budget.per == "round"
        left = math.inf
        if budget.labels is not None:
            used = self.labels if per_round else self.labels_total
            left = budget.labels - used
        if budget.interventions is not None:
            used = self.interventions if per_round else self.interventions_total
            if used >= budget.interventions and not ongoing:
                left = 0
        return max(left, 0)

    def starts_left(self, budget: LabelBudget | None) -> float:
        """Interventions that may still start (``inf`` without a bound on them)."""
        if budget is None or budget.interventions is None:
            return math.inf
        used = self.interventions if budget.per == "round" else self.interventions_total
        return max(budget.interventions - used, 0)

    def round_stats(self) -> dict[str, float]:
        """The round's account, for the round log (``dagger/labels_asked``, ...)."""
        stats = {
            "labels_asked": float(self.labels),
            "labels_total": float(self.labels_total),
            "interventions": float(self.interventions),
            "interventions_total": float(self.interventions_total),
            "intervention_length": self.labels / self.interventions if self.interventions else 0.0,
        }
        if self.gate_checked:
            stats["gate_precision"] = self.gate_hits / self.gate_checked
        for name, count in self.reasons.items():
            stats[f"gate_{name}"] = float(count)
        return stats

    def state(self) -> dict[str, int]:
        """The totals, saved with a model (a resumed run's budget goes on from them)."""
        return {
            "labels_total": self.labels_total,
            "interventions_total": self.interventions_total,
        }
