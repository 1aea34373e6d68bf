"""The handwriting recognition task ``DaggerGym/Handwriting-v0`` (reference Figure 12, §4.2).

The family's files by role (see ``docs/adding-a-task.md``): no dynamics, since a structured
prediction task's state only moves to the next character, whatever the action (that and the
reward, the Hamming loss, are in :mod:`~dagger_gym.envs.handwriting.env`, the task); no expert
module, since the expert is the true letter, one line of the env; render:
:mod:`~dagger_gym.envs.handwriting.render`; the data: :mod:`~dagger_gym.envs.handwriting.corpus`
(the OCR letters and their converter); the id in
:mod:`~dagger_gym.envs.handwriting.registration`.
"""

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
