"""An expert that costs a set CPU time per label: a stand-in for a planner or a human.

In interactive imitation the expert's cost per label dominates (the platformer's planner
searches at every label; other experts run a simulator's rollouts), which is why collection on
Ray (``docs/architecture.md``) labels in parallel workers. ``CostlyExpert(expert, seconds=0.005)``
labels as ``expert`` does, after *computing* for ``seconds`` (a busy loop, not a sleep: a sleeping
expert would scale with workers on any number of cores and hide what collection really
costs). ``benchmarks/distributed_collection.py`` uses it for its expensive case.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym

from dagger_gym.experts.base import Expert, _batch_size

__all__ = ["CostedExpert", "CostlyExpert"]


class CostlyExpert(Expert):
    """Labels as ``expert`` does, spending ``seconds`` of CPU on every label.

    Args:
        expert: The expert whose labels are returned.
        seconds: CPU time per label (per row of a batch).
    """

    def __init__(self, expert: Expert, seconds: float) -> None:
        if not seconds >= 0.0:
            raise ValueError(f"seconds must be >= 0, got {seconds}.")
        super().__init__(expert.action_space)
        self.expert = expert
        self.seconds = float(seconds)
        self.privileged = expert.privileged

    def __repr__(self) -> str:
        return f"CostlyExpert({self.expert!r}, seconds={self.seconds})"

    def _spend(self, labels: int) -> None:
        end = time.perf_counter() + self.seconds * labels
        while time.perf_counter() < end:
            pass

    def _label(self, observation: Any, env: gym.Env[Any, Any] | None) -> Any:
        self._spend(1)
        return self.expert.label(observation, env)

    def _label_batch(self, observations: Any) -> Any:
        self._spend(_batch_size(observations))
        return self.expert.label_batch(observations)


class CostedExpert(Expert):
    """A simulated expert with a price: per label it gives and per context switch.

    For benchmarks of robot-gated imitation (the expert is a person, whose attention costs more
    to regain than to keep): the trainers charge it each step with the labels the step kept and
    the interventions it started (:meth:`charge`, called by every imitation trainer's account),
    so that "the cost to reach the expert's level" is one number, :attr:`cost`. It also counts
    the labels it really computed (:attr:`labels_given`), which for the trainers that ask on
    demand equals the labels charged. Under ``SubprocVecEnv`` the labels are computed in the
    workers' copies, so :attr:`labels_given` of this object counts only this process's.

    Args:
        expert: The expert whose labels are returned.
        per_label: The price of one label.
        per_switch: The price of one context switch (an intervention starting).

    Attributes:
        cost: What the labels and switches charged so far cost.
        labels_charged: Labels charged so far.
        switches_charged: Context switches charged so far.
        labels_given: Labels this object computed.
    """

    def __init__(self, expert: Expert, per_label: float = 1.0, per_switch: float = 0.0) -> None:
        for name, price in (("per_label", per_label), ("per_switch", per_switch)):
            if not price >= 0.0:
                raise ValueError(f"{name} must be a price >= 0, got {price}.")
        super().__init__(expert.action_space)
        self.expert = expert
        self.per_label = float(per_label)
        self.per_switch = float(per_switch)
        self.privileged = expert.privileged
        self.cost = 0.0
        self.labels_charged = 0
        self.switches_charged = 0
        self.labels_given = 0

    def __repr__(self) -> str:
        return (
            f"CostedExpert({self.expert!r}, per_label={self.per_label}, "
            f"per_switch={self.per_switch})"
        )

    def charge(self, labels: int, switches: int) -> None:
        """Charge a step's kept labels and the interventions it started."""
        self.labels_charged += labels
        self.switches_charged += switches
        self.cost += self.per_label * labels + self.per_switch * switches

    def _label(self, observation: Any, env: gym.Env[Any, Any] | None) -> Any:
        self.labels_given += 1
        return self.expert.label(observation, env)

    def _label_batch(self, observations: Any) -> Any:
        self.labels_given += _batch_size(observations)
        return self.expert.label_batch(observations)
