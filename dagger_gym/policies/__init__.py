"""Policies beyond SB3's: mixtures, non-stationary, linear, and ensembles.

Mixtures serve SMILe and SEARN, non-stationary policies forward training, ensembles the
robot-gated trainers' novelty.

Also the lean deterministic ``predict`` that collection and evaluation act through
(:mod:`~dagger_gym.policies.lean`).
"""

from dagger_gym.policies.ensemble import BootstrapTable, EnsemblePolicy
from dagger_gym.policies.lean import LeanPredictor, lean_predictor, predict_actions
from dagger_gym.policies.linear import (
    BOX_LOSSES,
    DISCRETE_LOSSES,
    MULTI_BINARY_LOSSES,
    LinearPolicy,
)
from dagger_gym.policies.mixture import MixturePolicy
from dagger_gym.policies.nonstationary import NonStationaryPolicy
from dagger_gym.policies.protocol import TrainablePolicy, WeightedMixture, is_composite

__all__ = [
    "BOX_LOSSES",
    "DISCRETE_LOSSES",
    "MULTI_BINARY_LOSSES",
    "BootstrapTable",
    "EnsemblePolicy",
    "LeanPredictor",
    "LinearPolicy",
    "MixturePolicy",
    "NonStationaryPolicy",
    "TrainablePolicy",
    "WeightedMixture",
    "is_composite",
    "lean_predictor",
    "predict_actions",
]
