"""Gymnasium wrappers of dagger-gym, one job each (``dagger_gym.wrappers``).

The ``info`` keys are defined in :mod:`dagger_gym.info_keys` and re-exported here.
"""

from dagger_gym.info_keys import EXPERT_ACTION_KEY, EXPERT_ERROR_KEY, TASK_METRICS_KEY
from dagger_gym.wrappers.clone_state import CloneState
from dagger_gym.wrappers.query_expert import QueryExpert, expert_action_from

__all__ = [
    "EXPERT_ACTION_KEY",
    "EXPERT_ERROR_KEY",
    "TASK_METRICS_KEY",
    "CloneState",
    "QueryExpert",
    "expert_action_from",
]
