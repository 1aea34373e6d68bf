"""Shared fixtures: single-threaded torch for every test; Ray on loopback only."""

from __future__ import annotations

import os

import pytest
import torch

torch.set_num_threads(1)
# The same for the commands the tests start (dagger-gym train, python -c ...): two processes
# each with a thread per core would fight over the cores of a busy machine.
os.environ.setdefault("OMP_NUM_THREADS", "1")
# Ray's nodes bind the machine's outward address unless it thinks clusters are off; with this
# (read when Ray is imported) every simulated node of tests/test_distributed.py is 127.0.0.1.
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")


RAY_MODULES = {"test_distributed.py", "test_ray_faults.py"}
"""Test files that start Ray clusters: run in one xdist worker, one after another."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.name in RAY_MODULES:
            item.add_marker(pytest.mark.xdist_group("ray"))


@pytest.fixture
def cartpole_expert():
    from dagger_gym.experts import expert_for

    return expert_for("CartPole-v1")
