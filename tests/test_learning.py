"""DAgger and BC reach the expert's return within a stated label budget (reference Fig. 7, 8).

Each run's label budget is exactly ``learn(total_timesteps)``: every collected step is labelled.
The final policy is scored on 20 deterministic episodes from seeds the trainer never saw.
"""

from __future__ import annotations

import gymnasium as gym
import pytest
from stable_baselines3.common.evaluation import evaluate_policy

from dagger_gym.trainers import BC, DAgger

CARTPOLE_LABELS = 1000  # the issue asks for at most 2,000 for DAgger
PENDULUM_LABELS = 10_000


def _score(model, env_id: str) -> float:
    env = gym.make(env_id)
    env.reset(seed=2024)
    mean, _ = evaluate_policy(model, env, n_eval_episodes=20, deterministic=True)
    return float(mean)


@pytest.mark.parametrize("trainer", [DAgger, BC], ids=["DAgger", "BC"])
def test_cartpole_reaches_the_expert_within_1000_labels(trainer):
    model = trainer(
        "MlpPolicy",
        "CartPole-v1",
        steps_per_round=250,
        seed=0,
        learner_kwargs={"gradient_steps": 500},
    )
    model.learn(CARTPOLE_LABELS)
    assert len(model.dataset) == CARTPOLE_LABELS
    assert _score(model, "CartPole-v1") >= 475


@pytest.mark.parametrize("trainer", [DAgger, BC], ids=["DAgger", "BC"])
def test_pendulum_reaches_minus_200_within_10000_labels(trainer):
    model = trainer(
        "MlpPolicy",
        "Pendulum-v1",
        steps_per_round=2000,
        seed=0,
        learner_kwargs={"gradient_steps": 3000},
    )
    model.learn(PENDULUM_LABELS)
    assert len(model.dataset) == PENDULUM_LABELS
    assert _score(model, "Pendulum-v1") >= -200
