"""Experts: the policies pi* that label the learner's states (reference §3.3)."""

from dagger_gym.experts.base import (
    CallableExpert,
    EnvExpert,
    Expert,
    ExpertError,
    SB3Expert,
    as_expert,
    check_action_space,
)
from dagger_gym.experts.costly import CostedExpert, CostlyExpert
from dagger_gym.experts.human import HumanExpert, InterveningExpert
from dagger_gym.experts.human_input import HumanInput, KeyMap, PygameKeySource, ScriptedKeySource
from dagger_gym.experts.registry import (
    SHIPPED_EXPERTS,
    expert_for,
    register_expert,
    shipped_expert_ids,
    shipped_experts,
)

__all__ = [
    "SHIPPED_EXPERTS",
    "CallableExpert",
    "CostedExpert",
    "CostlyExpert",
    "EnvExpert",
    "Expert",
    "ExpertError",
    "HumanExpert",
    "HumanInput",
    "InterveningExpert",
    "KeyMap",
    "PygameKeySource",
    "SB3Expert",
    "ScriptedKeySource",
    "as_expert",
    "check_action_space",
    "expert_for",
    "register_expert",
    "shipped_expert_ids",
    "shipped_experts",
]
