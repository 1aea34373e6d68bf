"""Trainers reach the expert's return within a stated label budget (reference Fig. 7, 8).

Each run's label budget is exactly ``learn(total_timesteps)``: every collected step is labelled.
The final policy is scored on deterministic episodes from seeds the trainer never saw. The full
budgets are marked slow (``pytest -m slow``); the small budgets below keep a learning check for
every trainer in the default suite. The slow runs of the other trainers are in test_family.py.
"""

from __future__ import annotations

import gymnasium as gym
import pytest
from stable_baselines3.common.evaluation import evaluate_policy

from dagger_gym.trainers import BC, SEARN, AggreVaTe, DAgger, ForwardTraining, SMILe

CARTPOLE_LABELS = 1000  # the issue asks for at most 2,000 for DAgger
PENDULUM_LABELS = 10_000


def _score(model, env_id: str, episodes: int = 20) -> float:
    env = gym.make(env_id)
    env.reset(seed=2024)
    mean, _ = evaluate_policy(model, env, n_eval_episodes=episodes, deterministic=True)
    return float(mean)


@pytest.mark.slow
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


@pytest.mark.slow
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


# A few hundred labels already take every trainer well past a random policy (about 20 steps) or a
# constant action (about 9): a broken trainer fails here in the default suite, and the runs above
# (marked slow) and those of test_family.py check the full budgets.
QUICK_LEARNERS = {
    "DAgger": (DAgger, {"steps_per_round": 250, "learner_kwargs": {"gradient_steps": 200}}, 500),
    "BC": (BC, {"steps_per_round": 250, "learner_kwargs": {"gradient_steps": 200}}, 500),
    "SMILe": (
        SMILe,
        {"alpha": 0.3, "steps_per_round": 250, "learner_kwargs": {"gradient_steps": 200}},
        750,
    ),
    "SEARN": (
        SEARN,
        {
            "alpha": 0.5,
            "cost_estimate": "expert",
            "steps_per_round": 250,
            "learner_kwargs": {"gradient_steps": 200},
        },
        500,
    ),
    "ForwardTraining": (
        ForwardTraining,
        {
            "horizon": 100,
            "steps_per_policy": 50,
            "steps_per_round": 100,
            "learner_kwargs": {"gradient_steps": 100},
        },
        100_000,
    ),
    "AggreVaTe": (
        AggreVaTe,
        {
            "steps_per_round": 200,
            "sample_probability": 0.1,
            "rollout_horizon": 30,
            "learner_kwargs": {"gradient_steps": 100},
        },
        400,
    ),
}


@pytest.mark.parametrize("name", sorted(QUICK_LEARNERS))
def test_a_small_budget_already_beats_a_random_policy(name):
    trainer, kwargs, budget = QUICK_LEARNERS[name]
    model = trainer("MlpPolicy", "CartPole-v1", seed=0, n_eval_episodes=0, **kwargs)
    model.learn(budget)
    assert _score(model, "CartPole-v1", episodes=5) >= 100
