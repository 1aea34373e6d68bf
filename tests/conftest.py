"""Shared fixtures: single-threaded torch for every test; Ray on loopback only."""

from __future__ import annotations

import os

import pytest
import torch

torch.set_num_threads(1)
# Ray's nodes bind the machine's outward address unless it thinks clusters are off; with this
# (read when Ray is imported) every simulated node of tests/test_distributed.py is 127.0.0.1.
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")


@pytest.fixture
def cartpole_expert():
    from dagger_gym.experts import expert_for

    return expert_for("CartPole-v1")
