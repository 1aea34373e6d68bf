"""Shared fixtures: single-threaded torch for every test."""

from __future__ import annotations

import pytest
import torch

torch.set_num_threads(1)


@pytest.fixture
def cartpole_expert():
    from dagger_gym.experts import expert_for

    return expert_for("CartPole-v1")
