"""Gymnasium wrappers of dagger-gym, one job each (``dagger_gym.wrappers``)."""

from dagger_gym.wrappers.clone_state import CloneState
from dagger_gym.wrappers.query_expert import (
    EXPERT_ACTION_KEY,
    EXPERT_ERROR_KEY,
    QueryExpert,
    expert_action_from,
)

__all__ = [
    "EXPERT_ACTION_KEY",
    "EXPERT_ERROR_KEY",
    "CloneState",
    "QueryExpert",
    "expert_action_from",
]
