"""What a collector is to the round loop: it returns a round's rows and counters, nothing more.

Collection is step 1 of every reduction (Algorithm 4.1's "sample T-step trajectories using
pi_i"): run the current predictor, and keep what it meets with its labels. A collector does
that and hands the round back as a :class:`CollectedRound`; only the round loop
(:class:`~dagger_gym.trainers.loop.rounds.RoundAlgorithm`) appends the rows to the aggregated
dataset D, after the whole round has arrived, so that a round stopped or failed midway adds
nothing twice and a retried Ray shard is never counted twice.

The local collector (:class:`~dagger_gym.trainers.collectors.local.RoundCollector`) and the Ray
collector (:class:`~dagger_gym.trainers.collectors.ray.RayCollector`) implement
:class:`Collector`. A trainer says what it allows with class attributes
(``collects_remotely``, ``ends_rounds_itself``), never by comparing its methods.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

__all__ = [
    "Act",
    "CollectedRound",
    "CollectedStep",
    "Collector",
    "Progress",
    "Record",
    "RoundRows",
    "Rows",
    "select_rows",
]

Rows = dict[str, Any]
"""One batch of dataset rows, as :meth:`AggregatedDataset.extend`'s keyword arguments
(``observations``, ``actions``, ``episodes``, ``steps`` and optionally ``costs``)."""

Act = Callable[[Any, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""(observations, expert labels) -> (actions to execute, mask of envs where the expert acts)."""

Record = Callable[[Any, np.ndarray, np.ndarray], "Rows | None"]
"""(observations, expert labels, mask of envs whose rows may be kept) -> the rows kept."""

Progress = Callable[[int, int], int]
"""(rows recorded this round, env steps taken this round) -> how much of the round is done."""


def select_rows(obs: Any, mask: np.ndarray) -> Any:
    """The rows of a (possibly Dict) observation batch where ``mask`` holds."""
    if isinstance(obs, dict):
        return {key: value[mask] for key, value in obs.items()}
    return obs[mask]


class RoundRows:
    """The rows a round has kept so far, in the order they were recorded."""

    def __init__(self) -> None:
        self._batches: list[Rows] = []
        self._count = 0

    def __len__(self) -> int:
        return self._count

    def add(self, rows: Rows | None) -> None:
        """Keep a batch (None or an empty batch: nothing)."""
        if rows is None or not len(rows["actions"]):
            return
        self._batches.append(rows)
        self._count += len(rows["actions"])

    def merged(self) -> Rows | None:
        """Every batch joined into one (None if the round kept no row)."""
        if not self._batches:
            return None
        if len(self._batches) == 1:
            return self._batches[0]
        return {key: _join([batch[key] for batch in self._batches]) for key in self._batches[0]}


def _join(values: list[Any]) -> Any:
    if values[0] is None:
        return None
    if isinstance(values[0], dict):
        return {key: np.concatenate([value[key] for value in values]) for key in values[0]}
    return np.concatenate(values)


@dataclass
class CollectedStep:
    """What one vectorised step returned (for the trainer's SB3 bookkeeping and callbacks)."""

    observations: Any
    rewards: np.ndarray
    dones: np.ndarray
    infos: list[dict[str, Any]]
    counted: int
    """Env steps this step counts for: ``n_envs``, or fewer on a round's last, partial step."""


@dataclass
class CollectedRound:
    """A round as a collector returns it: the rows to aggregate and what it cost."""

    rows: Rows | None
    """The rows kept, merged (None: none)."""
    completed: bool
    """False if a callback stopped the round (its rows are still real labels, and kept)."""
    steps_collected: int = 0
    """Env steps taken in the round (the budget's unit)."""
    expert_actions_executed: int = 0
    """Steps where the expert's action was executed (beta_i's draw, BC, a takeover)."""
    simulated_steps: int = 0
    """Steps simulated from cloned states (SEARN's and AggreVaTe's rollouts)."""
    expert_queries: int = 0
    """Labels asked on demand (robot-gated trainers; the others' labels are their rows)."""
    budget_spent: bool = False
    """Whether the round ended because the label budget was spent."""
    extras: dict[str, float] = field(default_factory=dict)
    """More round statistics a collector reports (e.g. the driver's CPU seconds on Ray)."""

    @property
    def n_rows(self) -> int:
        """Rows kept."""
        return 0 if self.rows is None else len(self.rows["actions"])


class Collector(Protocol):
    """What the round loop asks of a collector (local or on Ray)."""

    n_envs: int
    evaluates_remotely: bool
    """Whether the collector can run the round's evaluation where it collects (Ray)."""

    @property
    def started(self) -> bool:
        """Whether :meth:`start` ran (the envs are reset and their first labels known)."""
        ...

    @property
    def next_episode(self) -> int:
        """An id above every episode id given so far (where a resumed run starts numbering)."""
        ...

    def start(self, observations: Any) -> None:
        """Begin collecting from freshly reset envs."""
        ...

    def begin_round(self, seed: int, round_number: int) -> None:
        """Draw the round's random streams (one per env)."""
        ...

    def collect(
        self,
        n_steps: int,
        act: Act,
        record: Record,
        on_step: Callable[[CollectedStep], bool],
        progress: Progress | None = None,
        budget_left: Callable[[], int] | None = None,
        after_step: Callable[[], None] | None = None,
        labels_left: Callable[[int], int] | None = None,
    ) -> CollectedRound:
        """Collect one round; the caller appends its rows to D."""
        ...

    def close(self) -> None:
        """Release what the collector holds (Ray workers); the local one holds nothing."""
        ...

    def evaluate(self, evaluator: Any) -> dict[str, float] | None:
        """The round's evaluation where the collector runs (None: run it in the driver)."""
        ...
