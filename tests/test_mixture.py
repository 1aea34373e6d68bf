"""MixturePolicy: draw frequencies, the expert's share, per-episode draws, save/load."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.vec_env import DummyVecEnv

from dagger_gym.learners import imitation_losses
from dagger_gym.policies.mixture import MixturePolicy

OBS = gym.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
ACT = gym.spaces.Discrete(3)


def lr(_: float) -> float:
    return 1e-3


class ConstantPolicy(BasePolicy):
    """Returns ``value`` whatever the observation (a buffer, so it survives save/load)."""

    def __init__(self, observation_space, action_space, lr_schedule, value: int = 0) -> None:
        super().__init__(observation_space, action_space)
        self.register_buffer("value", torch.tensor(int(value)))
        self.weight = torch.nn.Parameter(torch.zeros(1))
        self.optimizer = torch.optim.SGD(self.parameters(), lr=lr_schedule(1))

    def _predict(self, observation, deterministic: bool = False) -> torch.Tensor:
        rows = next(iter(observation.values())) if isinstance(observation, dict) else observation
        return self.value.expand(rows.shape[0]).clone()

    def _get_constructor_parameters(self):
        return {
            "observation_space": self.observation_space,
            "action_space": self.action_space,
            "lr_schedule": self._dummy_schedule,
            "value": int(self.value),
        }


def constant_spec(value: int) -> dict:
    return {"policy_class": ConstantPolicy, "kwargs": {"value": value}}


def two_constants(**kwargs) -> MixturePolicy:
    specs = [constant_spec(0), constant_spec(1)]
    return MixturePolicy(OBS, ACT, lr, component_specs=specs, weights=(0.3, 0.7), **kwargs)


class CountEnv(gym.Env):
    """Fixed-length episodes; the reward is the action, the observation the time step."""

    def __init__(self, length: int = 5) -> None:
        self.observation_space = OBS
        self.action_space = ACT
        self.length = length
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return np.zeros(2, dtype=np.float32), {}

    def step(self, action):
        self._t += 1
        obs = np.full(2, self._t / self.length, dtype=np.float32)
        return obs, float(action), self._t >= self.length, False, {}


def test_step_draws_match_weights():
    policy = two_constants(seed=0)
    actions, state = policy.predict(np.zeros((10_000, 2), dtype=np.float32))
    assert state is None and actions.shape == (10_000,)
    assert abs(np.mean(actions == 1) - 0.7) < 0.02
    assert set(np.unique(actions)) == {0, 1}
    single, _ = policy.predict(np.zeros(2, dtype=np.float32), deterministic=True)
    assert np.shape(single) == () and int(single) in (0, 1)


def test_draw_components_with_expert_and_without_expert():
    policy = two_constants(expert_weight=0.5, seed=1)
    expert, learned = policy.component_probabilities()
    assert expert == 0.5 and np.allclose(learned, [0.15, 0.35])
    draws = policy.draw_components(10_000, np.random.default_rng(2))
    assert abs(np.mean(draws == -1) - 0.5) < 0.02
    assert abs(np.mean(draws[draws >= 0] == 1) - 0.7) < 0.02
    actions = policy.predict_components(np.zeros((len(draws), 2), dtype=np.float32), draws)
    assert np.array_equal(actions[draws >= 0], draws[draws >= 0]) and not actions[draws < 0].any()
    assert policy.without_expert() is policy and policy.expert_weight == 0.0
    assert np.allclose(policy.component_probabilities()[1], [0.3, 0.7])
    assert not np.any(policy.draw_components(1000) == -1)


def test_add_component_and_mix_in_follow_searn_update():
    policy = MixturePolicy(OBS, ACT, lr, expert_weight=1.0)
    assert np.all(policy.draw_components(100) == -1)
    with pytest.raises(RuntimeError, match="no learned component"):
        policy.predict(np.zeros(2, dtype=np.float32))
    alpha = 0.2
    for value in range(3):
        policy.mix_in(ConstantPolicy(OBS, ACT, lr, value=value), alpha)
    expert, learned = policy.component_probabilities()
    assert np.isclose(expert, 0.8**3)
    assert np.allclose(learned, [alpha * 0.8**2, alpha * 0.8, alpha])
    assert np.allclose(policy.weights, learned / (1 - 0.8**3))  # §3.4's renormalised h~_N
    policy.add_component(ConstantPolicy(OBS, ACT, lr, value=2), 0.0)
    assert policy.n_components == 4 and policy.weights[-1] == 0.0
    assert policy.component_specs[-1] == constant_spec(2)


def test_episode_draws_fixed_within_episode_and_vary_across():
    policy = two_constants(draw="episode", seed=3)
    env = DummyVecEnv([lambda: Monitor(CountEnv(length=5)) for _ in range(4)])
    rewards, lengths = evaluate_policy(
        policy, env, n_eval_episodes=200, deterministic=True, return_episode_rewards=True
    )
    assert set(rewards) == {0.0, 5.0}  # all-0 or all-1 episodes: one component per episode
    assert abs(np.mean(np.asarray(rewards) == 5.0) - 0.7) < 0.1

    obs = np.zeros((50, 2), dtype=np.float32)
    actions, state = policy.predict(obs, None, np.ones(50, dtype=bool))
    for _ in range(3):
        again, state = policy.predict(obs, state, np.zeros(50, dtype=bool))
        assert np.array_equal(again, actions) and np.array_equal(state[0], actions)
    restart = np.arange(50) < 25
    redrawn, _ = policy.predict(obs, state, restart)
    assert np.array_equal(redrawn[25:], actions[25:]) and not np.array_equal(redrawn, actions)


def test_step_mode_works_in_evaluate_policy():
    env = DummyVecEnv([lambda: Monitor(CountEnv(length=5)) for _ in range(2)])
    rewards, _ = evaluate_policy(two_constants(seed=4), env, 40, return_episode_rewards=True)
    assert any(0.0 < r < 5.0 for r in rewards)  # components change within episodes


def test_seeded_draws_are_reproducible():
    obs = np.zeros((100, 2), dtype=np.float32)
    first, second = two_constants(seed=5), two_constants(seed=5)
    a = [first.predict(obs)[0] for _ in range(3)]
    assert all(np.array_equal(x, second.predict(obs)[0]) for x in a)
    first.reseed(5)
    assert np.array_equal(first.predict(obs)[0], a[0])
    second.reseed(5)
    second.predict(obs)
    assert np.array_equal(first.draw_components(50), second.draw_components(50))


def test_mixed_component_classes_and_deterministic_components():
    torch.manual_seed(0)
    actor = ActorCriticPolicy(OBS, ACT, lr, net_arch=[8])
    policy = MixturePolicy(OBS, ACT, lr, seed=6)
    policy.add_component(actor, 1.0)
    policy.add_component(ConstantPolicy(OBS, ACT, lr, value=2), 0.0)
    obs = np.random.default_rng(0).uniform(-1, 1, (64, 2)).astype(np.float32)
    expected, _ = actor.predict(obs, deterministic=True)
    assert np.array_equal(policy.predict(obs, deterministic=True)[0], expected)
    policy.set_weights([0.0, 1.0])
    assert np.all(policy.predict(obs, deterministic=True)[0] == 2)


def test_dict_observations():
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy

    obs_space = gym.spaces.Dict({"a": OBS, "b": gym.spaces.Box(0.0, 1.0, (3,), np.float32)})
    policy = MixturePolicy(obs_space, ACT, lr, seed=7, draw="episode")
    policy.add_component(MultiInputActorCriticPolicy(obs_space, ACT, lr, net_arch=[8]), 1.0)
    policy.add_component(ConstantPolicy(obs_space, ACT, lr, value=2), 1.0)
    batch = {key: np.stack([space.sample() for _ in range(16)]) for key, space in obs_space.items()}
    actions, state = policy.predict(batch)
    assert actions.shape == (16,) and np.all(actions[state[0] == 1] == 2)
    single, _ = policy.predict({key: v[0] for key, v in batch.items()})
    assert np.shape(single) == ()


def test_save_load_round_trips(tmp_path):
    torch.manual_seed(1)
    policy = two_constants(expert_weight=0.25, draw="episode", seed=8)
    policy.add_component(ActorCriticPolicy(OBS, ACT, lr, net_arch=[8]), 0.5)
    obs = np.random.default_rng(1).uniform(-1, 1, (500, 2)).astype(np.float32)

    rebuilt = MixturePolicy(**policy._get_constructor_parameters())
    torch.save(policy.state_dict(), tmp_path / "mixture.pt")
    rebuilt.load_state_dict(torch.load(tmp_path / "mixture.pt"))
    policy.save(str(tmp_path / "policy.pth"))
    loaded = MixturePolicy.load(str(tmp_path / "policy.pth"))
    policy.reseed(8)
    expected = policy.predict(obs, deterministic=True)[0]
    for other in (rebuilt, loaded):
        assert np.allclose(other.weights, policy.weights)
        assert other.expert_weight == 0.25 and other.draw == "episode"
        assert np.array_equal(other.predict(obs, deterministic=True)[0], expected)


def test_mixture_is_not_trained_directly_and_errors_are_clear():
    policy = two_constants()
    batch = {"obs": torch.zeros(4, 2), "actions": torch.zeros(4, dtype=torch.int64)}
    with pytest.raises(TypeError, match="not trained directly"):
        imitation_losses(policy, batch)
    with pytest.raises(ValueError, match="one weight per component"):
        policy.set_weights([1.0])
    with pytest.raises(ValueError, match="expert_weight"):
        policy.expert_weight = 1.5
    with pytest.raises(ValueError, match="draw"):
        MixturePolicy(OBS, ACT, lr, draw="trajectory")
    with pytest.raises(ValueError, match="spaces"):
        policy.add_component(ConstantPolicy(OBS, gym.spaces.Discrete(5), lr), 1.0)
    episodic = two_constants(draw="episode")
    with pytest.raises(ValueError, match="predict_components"):
        episodic.predict(np.zeros((2, 2), np.float32), (np.array([-1, 0]),))
