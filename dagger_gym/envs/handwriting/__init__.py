"""The handwriting recognition task ``DaggerGym/Handwriting-v0`` (reference Figure 12, §4.2)."""

from __future__ import annotations

from dagger_gym.envs.handwriting.env import (
    N_PIXELS,
    N_SYMBOLS,
    START,
    TEST_FOLDS,
    TRAIN_FOLDS,
    HandwritingEnv,
)

__all__ = ["N_PIXELS", "N_SYMBOLS", "START", "TEST_FOLDS", "TRAIN_FOLDS", "HandwritingEnv"]
