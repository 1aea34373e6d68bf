"""The ``info`` keys dagger-gym's envs, wrappers and trainers agree on (no dependencies).

They live here, below every layer that uses them, so that an env can name a key without
importing a wrapper (a lower layer never imports a higher one); :mod:`dagger_gym.wrappers`
re-exports them.
"""

from __future__ import annotations

__all__ = ["EXPERT_ACTION_KEY", "EXPERT_ERROR_KEY", "TASK_METRICS_KEY"]

EXPERT_ACTION_KEY = "expert_action"
"""The ``info`` key under which ``QueryExpert`` puts the expert's label."""

EXPERT_ERROR_KEY = "expert_error"
"""The ``info`` key under which ``QueryExpert(defer_errors=True)`` puts an expert's traceback."""

TASK_METRICS_KEY = "task_metrics"
"""The ``info`` key of an episode's last step holding the task's own measures of the episode.

A dict of numbers, such as ``{"falls_per_lap": 0.0, "weight": 1.0}``; ``"weight"``, where
present, is how much the episode counts in a mean over episodes. The trainers' evaluation
averages every other entry over its episodes (weighted) and logs it as ``eval/<name>``.
"""
