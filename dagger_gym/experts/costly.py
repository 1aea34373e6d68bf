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

__all__ = ["CostlyExpert"]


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
