"""Spaces: Dict observations (MultiInputPolicy), images (CnnPolicy), every action space."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.envs import (
    IdentityEnv,
    IdentityEnvBox,
    IdentityEnvMultiBinary,
    IdentityEnvMultiDiscrete,
)
from stable_baselines3.common.evaluation import evaluate_policy
from support import DictCartPole, DotImageEnv

from dagger_gym.experts import CallableExpert, EnvExpert, expert_for
from dagger_gym.trainers import DAgger


def test_dict_observations_train_with_multi_input_policy():
    flat = expert_for("CartPole-v1")
    expert = CallableExpert(
        lambda obs: flat.label_batch(np.concatenate([obs["cart"], obs["pole"]], axis=1)),
        gym.spaces.Discrete(2),
    )
    env = DictCartPole(gym.make("CartPole-v1"))
    model = DAgger(
        "MultiInputPolicy", env, expert=expert, steps_per_round=500, seed=0, n_eval_episodes=0
    )
    model.learn(1500)
    assert set(model.dataset.observations) == {"cart", "pole"}
    mean, _ = evaluate_policy(model, DictCartPole(gym.make("CartPole-v1")), n_eval_episodes=5)
    assert mean >= 300


def test_image_observations_train_with_cnn_policy_and_stay_uint8():
    env = DotImageEnv()
    model = DAgger(
        "CnnPolicy",
        env,
        expert=EnvExpert(env.action_space),
        steps_per_round=300,
        seed=0,
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 150},
    )
    model.learn(600)
    assert model.dataset.observations.dtype == np.uint8
    mean, _ = evaluate_policy(model, DotImageEnv(), n_eval_episodes=10)
    assert mean >= 9.0  # out of 10 steps: the CNN reads the image


@pytest.mark.parametrize(
    "make_env",
    [
        lambda: IdentityEnv(4, ep_length=20),
        lambda: IdentityEnvMultiDiscrete(3, ep_length=20),
        lambda: IdentityEnvMultiBinary(3, ep_length=20),
        lambda: IdentityEnvBox(ep_length=20),
    ],
    ids=["Discrete", "MultiDiscrete", "MultiBinary", "Box"],
)
def test_every_action_space_is_imitated(make_env):
    env = make_env()
    space = env.action_space

    def identity(obs: np.ndarray) -> np.ndarray:
        if isinstance(space, gym.spaces.Box):
            return np.clip(obs, space.low, space.high)
        return obs

    expert = CallableExpert(identity, space)
    model = DAgger("MlpPolicy", env, expert=expert, steps_per_round=500, seed=0, n_eval_episodes=0)
    model.learn(1000)
    obs = np.stack([env.observation_space.sample() for _ in range(200)])
    predicted, _ = model.predict(obs, deterministic=True)
    if isinstance(space, gym.spaces.Box):
        assert np.mean(np.abs(predicted - identity(obs))) < 0.1
    else:
        assert np.mean(np.all(predicted.reshape(200, -1) == obs.reshape(200, -1), axis=1)) > 0.9
