"""System identification (reference §4.3): learned dynamics models, exploration, controllers.

The trainers that use them are in :mod:`dagger_gym.trainers.sysid` (DAgger, Batch and Abbeel
system identification).
"""

from dagger_gym.sysid.controllers import AffineController, ControlTask, solve_controller
from dagger_gym.sysid.exploration import (
    EXPLORATIONS,
    ExpertExploration,
    ExplorationDistribution,
    NoisyExpertExploration,
    TargetExploration,
    make_exploration,
)
from dagger_gym.sysid.models import DynamicsModel, LinearModel, TimeVaryingLinearModel
from dagger_gym.sysid.neural import NeuralModel
from dagger_gym.sysid.registry import MODEL_CLASSES, check_count, make_model, single_env
from dagger_gym.sysid.transitions import Transitions, collect, collect_round, evaluate_controller

__all__ = [
    "EXPLORATIONS",
    "MODEL_CLASSES",
    "AffineController",
    "ControlTask",
    "DynamicsModel",
    "ExpertExploration",
    "ExplorationDistribution",
    "LinearModel",
    "NeuralModel",
    "NoisyExpertExploration",
    "TargetExploration",
    "TimeVaryingLinearModel",
    "Transitions",
    "check_count",
    "collect",
    "collect_round",
    "evaluate_controller",
    "make_exploration",
    "make_model",
    "single_env",
    "solve_controller",
]
