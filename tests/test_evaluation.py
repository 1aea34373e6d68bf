"""The round's evaluation: episodes batched in one VecEnv, each seeded by its own index."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.vec_env import VecNormalize

from dagger_gym.policies import MixturePolicy, NonStationaryPolicy
from dagger_gym.trainers.loop.evaluation import RoundEvaluator

SEED = 123


class AngleRule:
    """Push toward the pole's lean: episodes of very different lengths from different starts.

    Records the batch size of every ``predict`` call.
    """

    def __init__(self) -> None:
        self.batch_sizes: list[int] = []

    def predict(self, obs, state=None, episode_start=None, deterministic=False):
        obs = np.asarray(obs)
        batched = obs.ndim == 2
        obs = obs.reshape(-1, 4)
        self.batch_sizes.append(len(obs))
        actions = (obs[:, 2] + 0.05 * obs[:, 0] > 0).astype(np.int64)
        return (actions if batched else actions[0]), state


def _alone(policy, k: int, env_id: str = "CartPole-v1") -> tuple[float, int]:
    """Episode k run by itself in a plain env reset with its seed."""
    env = Monitor(gym.make(env_id))
    obs, _ = env.reset(seed=SEED + k)
    state, start, done, total, length = None, np.ones(1, dtype=bool), False, 0.0, 0
    while not done:
        action, state = policy.predict(
            obs[None], state=state, episode_start=start, deterministic=True
        )
        obs, reward, terminated, truncated, _ = env.step(int(action[0]))
        total, length, done = total + float(reward), length + 1, terminated or truncated
        start = np.zeros(1, dtype=bool)
    return total, length


def _evaluator(n_episodes=6, n_envs=None, source="CartPole-v1") -> RoundEvaluator:
    return RoundEvaluator(source, {}, n_episodes, n_envs, SEED)


def test_batched_episodes_match_each_episode_run_alone_with_its_seed():
    policy = AngleRule()
    episodes = _evaluator().run_episodes(policy, None)
    # One forward pass per step for all six episodes, until the longest one ends.
    assert set(policy.batch_sizes) == {6} and len(policy.batch_sizes) == max(episodes.lengths)
    alone = [_alone(AngleRule(), k) for k in range(6)]
    assert episodes.rewards == [r for r, _ in alone]
    assert episodes.lengths == [n for _, n in alone]
    assert len(set(episodes.lengths)) > 1, "the start states should differ from seed to seed"


@pytest.mark.parametrize("n_envs", [1, 4, 8])
def test_scores_do_not_depend_on_how_many_envs_run_the_episodes(n_envs):
    default = _evaluator().run_episodes(AngleRule(), None)
    other = _evaluator(n_envs=n_envs).run_episodes(AngleRule(), None)
    assert other.rewards == default.rewards and other.lengths == default.lengths


def test_the_same_policy_scores_the_same_twice():
    torch.manual_seed(0)
    env = gym.make("CartPole-v1")
    policy = ActorCriticPolicy(env.observation_space, env.action_space, lambda _: 0.0)
    evaluator = _evaluator(n_episodes=5)
    first = evaluator.evaluate(policy, None)
    assert set(first) == {"eval_mean_reward", "eval_std_reward", "eval_mean_ep_length"}
    assert evaluator.evaluate(policy, None) == first


def test_a_non_stationary_policy_gets_its_time_step_back():
    torch.manual_seed(0)
    env = gym.make("CartPole-v1")
    policy = NonStationaryPolicy(
        env.observation_space, env.action_space, lambda _: 0.0, horizon=3, steps_per_component=4
    )
    episodes = _evaluator(n_episodes=4).run_episodes(policy, None)
    assert episodes.rewards == [_alone(policy, k)[0] for k in range(4)]


def test_a_per_episode_mixture_gets_its_state_back():
    torch.manual_seed(0)
    env = gym.make("CartPole-v1")
    spec = {"policy_class": ActorCriticPolicy, "kwargs": {}}
    mixture = MixturePolicy(
        env.observation_space, env.action_space, lambda _: 0.0, [spec, spec], draw="episode"
    )
    mixture.set_weights([1.0, 0.0])  # only component 0 is ever drawn: its returns, exactly
    episodes = _evaluator(n_episodes=3).run_episodes(mixture, None)
    assert episodes.rewards == [_alone(mixture.components[0], k)[0] for k in range(3)]


def test_returns_are_the_monitors_under_a_reward_changing_wrapper():
    venv = VecNormalize(make_vec_env("CartPole-v1", n_envs=2), norm_reward=True, norm_obs=False)
    episodes = _evaluator(n_episodes=3, source=venv).run_episodes(AngleRule(), None)
    assert episodes.rewards == [float(n) for n in episodes.lengths]  # CartPole: 1 per step
    assert episodes.rewards == [_alone(AngleRule(), k)[0] for k in range(3)]


class WordList(gym.Env):
    """Walks a fixed list of "words": word k lasts k + 1 steps, reports an accuracy and weight."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    action_space = gym.spaces.Discrete(2)
    accuracies = (1.0, 0.5, 0.0)
    weights = (1.0, 2.0, 5.0)

    def __init__(self) -> None:
        self.word, self.t = -1, 0

    @property
    def episodes_per_pass(self) -> int:
        return len(self.accuracies)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.word, self.t = (self.word + 1) % len(self.accuracies), 0
        return np.zeros(4, np.float32), {}

    def step(self, action):
        self.t += 1
        done = self.t > self.word
        info = {}
        if done:
            metrics = {"accuracy": self.accuracies[self.word], "weight": self.weights[self.word]}
            info["task_metrics"] = metrics
        return np.zeros(4, np.float32), 1.0, done, False, info


def test_all_walks_the_list_once_and_weights_the_task_metrics():
    evaluator = _evaluator(n_episodes="all", source=WordList())
    stats = evaluator.evaluate(AngleRule(), None)
    assert stats["eval_mean_ep_length"] == pytest.approx(2.0)  # words of 1, 2 and 3 steps
    assert stats["eval_accuracy"] == pytest.approx((1.0 * 1 + 0.5 * 2 + 0.0 * 5) / 8)
    assert evaluator.evaluate(AngleRule(), None)["eval_mean_ep_length"] == pytest.approx(2.0)


def test_a_mixture_is_scored_on_the_same_draws_every_round():
    from dagger_gym.trainers import SMILe

    model = SMILe(
        "MlpPolicy",
        "CartPole-v1",
        alpha=0.5,
        steps_per_round=100,
        n_eval_episodes=3,
        learner_kwargs={"gradient_steps": 3},
        seed=0,
    )
    model.learn(200)
    first = model._evaluator.run_episodes(model.policy, model.env)
    model.policy.predict(np.zeros((5, 4), dtype=np.float32))  # moves the mixture's generator
    second = model._evaluator.run_episodes(model.policy, model.env)
    np.testing.assert_array_equal(first.rewards, second.rewards)
