"""The shipped classic-control experts solve their tasks and label inside the action space."""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from dagger_gym.experts import expert_for
from dagger_gym.experts.classic_control import (
    AcrobotExpert,
    CartPoleExpert,
    MountainCarContinuousExpert,
    MountainCarExpert,
    PendulumExpert,
    discrete_lqr_gain,
)

EXPERTS = {
    "CartPole-v1": CartPoleExpert,
    "Pendulum-v1": PendulumExpert,
    "MountainCar-v0": MountainCarExpert,
    "MountainCarContinuous-v0": MountainCarContinuousExpert,
    "Acrobot-v1": AcrobotExpert,
}

README = Path(__file__).resolve().parents[1] / "README.md"

# Gymnasium's "solved" thresholds where it has one; Pendulum has none, -200 is the usual bar.
SOLVED = {
    "CartPole-v1": 500.0,
    "Pendulum-v1": -200.0,
    "MountainCar-v0": -110.0,
    "MountainCarContinuous-v0": 90.0,
    "Acrobot-v1": -100.0,
}


def _readme_levels() -> dict[str, tuple[float, int]]:
    """The README's "Experts shipped" table: env id -> (mean return, seeded episodes)."""
    section = README.read_text(encoding="utf-8").split("## Experts shipped", 1)[1]
    table = section.split("\n## ", 1)[0]
    levels = {}
    for match in re.finditer(r"^\| (\S+-v\d) \| [^|]+ \| (-?\d+(?:\.\d+)?) \((\d+)", table, re.M):
        levels[match[1]] = (float(match[2]), int(match[3]))
    return levels


def _mean_return(env_id: str, episodes: int) -> float:
    env = gym.make(env_id)
    expert = expert_for(env_id)
    returns = []
    for seed in range(episodes):
        observation, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            observation, reward, terminated, truncated, _ = env.step(expert.label(observation))
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    env.close()
    return float(np.mean(returns))


def test_the_readme_table_lists_every_classic_expert() -> None:
    assert set(_readme_levels()) == set(EXPERTS)


@pytest.mark.parametrize("env_id", sorted(EXPERTS))
def test_expert_reaches_the_readme_level_and_solves_its_task(env_id: str) -> None:
    level, episodes = _readme_levels()[env_id]
    mean = _mean_return(env_id, episodes)
    assert abs(mean - level) <= 0.5, f"README says {level:g} over {episodes} episodes: {mean:.2f}"
    assert mean >= SOLVED[env_id]


@pytest.mark.parametrize("env_id", sorted(EXPERTS))
def test_expert_for_returns_the_shipped_expert_with_the_env_action_space(env_id: str) -> None:
    expert = expert_for(env_id)
    assert type(expert) is EXPERTS[env_id]
    assert expert.action_space == gym.make(env_id).action_space


@pytest.mark.parametrize("env_id", sorted(EXPERTS))
def test_labels_lie_in_the_action_space_for_random_observations(env_id: str) -> None:
    env = gym.make(env_id)
    env.observation_space.seed(0)
    observations = np.stack([env.observation_space.sample() for _ in range(1000)])
    labels = expert_for(env_id).label_batch(observations)
    assert len(labels) == 1000
    assert all(env.action_space.contains(label) for label in labels)


def test_wrong_observation_shape_raises_with_the_expected_shape() -> None:
    with pytest.raises(ValueError, match=r"shape \(batch, 4\)"):
        CartPoleExpert().label_batch(np.zeros((3, 5)))


def test_lqr_gain_stabilises_the_linearised_pendulum() -> None:
    gain = PendulumExpert().lqr_gain
    dt, a, b = 0.05, 15.0, 3.0
    state_matrix = np.array([[1.0 + a * dt * dt, dt], [a * dt, 1.0]])
    input_matrix = np.array([[b * dt * dt], [b * dt]])
    closed_loop = state_matrix - input_matrix @ gain[None]
    assert np.max(np.abs(np.linalg.eigvals(closed_loop))) < 1.0
    with pytest.raises(ValueError, match="stabilisable"):
        discrete_lqr_gain(np.eye(1) * 2.0, np.zeros((1, 1)), np.eye(1), np.eye(1))
