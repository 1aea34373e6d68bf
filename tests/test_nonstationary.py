"""NonStationaryPolicy: component t acts at step t, resets, clamps, save/load, evaluate_policy."""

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
from dagger_gym.policies.nonstationary import NonStationaryPolicy

HORIZON = 4
OBS = gym.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
ACT = gym.spaces.Discrete(HORIZON)


def lr(_: float) -> float:
    return 1e-3


class ConstantPolicy(BasePolicy):
    """Returns its ``value`` buffer whatever the observation (restored by load_state_dict)."""

    def __init__(self, observation_space, action_space, lr_schedule) -> None:
        super().__init__(observation_space, action_space)
        self.register_buffer("value", torch.tensor(0))
        self.weight = torch.nn.Parameter(torch.zeros(1))
        self.optimizer = torch.optim.SGD(self.parameters(), lr=lr_schedule(1))

    def _predict(self, observation, deterministic: bool = False) -> torch.Tensor:
        return self.value.expand(observation.shape[0]).clone()

    def _get_constructor_parameters(self):
        return {
            "observation_space": self.observation_space,
            "action_space": self.action_space,
            "lr_schedule": self._dummy_schedule,
        }


def step_policy() -> NonStationaryPolicy:
    """Component t returns t."""
    policy = NonStationaryPolicy(OBS, ACT, lr, horizon=HORIZON, component_class=ConstantPolicy)
    for t in range(HORIZON):
        policy.component(t).value.fill_(t)
    return policy


class TimedEnv(gym.Env):
    """Reward 1 when the action is min(t, HORIZON - 1), where t is the step within the episode."""

    def __init__(self, length: int) -> None:
        self.observation_space = OBS
        self.action_space = ACT
        self.length = length
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return np.zeros(2, dtype=np.float32), {}

    def step(self, action):
        reward = float(int(action) == min(self._t, HORIZON - 1))
        self._t += 1
        return np.zeros(2, dtype=np.float32), reward, self._t >= self.length, False, {}


def test_component_t_acts_at_step_t_and_clamps_past_horizon():
    policy = step_policy()
    obs = np.zeros((3, 2), dtype=np.float32)
    state = None
    for t in range(HORIZON + 3):
        actions, state = policy.predict(obs, state, np.full(3, t == 0))
        assert np.all(actions == min(t, HORIZON - 1))
        assert np.all(state[0] == t + 1)


def test_episode_start_resets_per_env():
    policy = step_policy()
    obs = np.zeros((2, 2), dtype=np.float32)
    _, state = policy.predict(obs)
    _, state = policy.predict(obs, state, np.array([False, False]))
    actions, state = policy.predict(obs, state, np.array([True, False]))
    assert actions.tolist() == [0, 2] and state[0].tolist() == [1, 3]
    single, single_state = policy.predict(np.zeros(2, dtype=np.float32))
    assert np.shape(single) == () and int(single) == 0 and single_state[0].tolist() == [1]


@pytest.mark.parametrize("length", [HORIZON, HORIZON + 3])
def test_works_in_evaluate_policy(length):
    env = DummyVecEnv([lambda: Monitor(TimedEnv(length)) for _ in range(3)])
    rewards, lengths = evaluate_policy(step_policy(), env, 7, return_episode_rewards=True)
    assert rewards == [float(length)] * 7 and lengths == [length] * 7


def test_save_load_round_trip(tmp_path):
    policy = step_policy()
    policy.save(str(tmp_path / "policy.pth"))
    loaded = NonStationaryPolicy.load(str(tmp_path / "policy.pth"))
    rebuilt = NonStationaryPolicy(**policy._get_constructor_parameters())
    rebuilt.load_state_dict(policy.state_dict())
    obs = np.zeros((2, 2), dtype=np.float32)
    for other in (loaded, rebuilt):
        assert other.horizon == HORIZON and other.component_class is ConstantPolicy
        state = None
        for t in range(HORIZON + 1):
            actions, state = other.predict(obs, state)
            assert np.all(actions == min(t, HORIZON - 1))


def test_actor_critic_components_have_their_own_optimizers(tmp_path):
    torch.manual_seed(0)
    policy = NonStationaryPolicy(OBS, ACT, lr, horizon=3, component_kwargs={"net_arch": [8]})
    assert all(isinstance(policy.component(t), ActorCriticPolicy) for t in range(3))
    optimizers = [policy.optimizer_for(t) for t in range(3)]
    assert len({id(o) for o in optimizers}) == 3
    params = {id(p) for p in optimizers[1].param_groups[0]["params"]}
    assert params == {id(p) for p in policy.component(1).parameters()}
    obs = np.random.default_rng(0).uniform(-1, 1, (8, 2)).astype(np.float32)
    policy.save(str(tmp_path / "ac.pth"))
    loaded = NonStationaryPolicy.load(str(tmp_path / "ac.pth"))
    state_a = state_b = None
    for t in range(3):
        expected, _ = policy.component(t).predict(obs, deterministic=True)
        a, state_a = policy.predict(obs, state_a, deterministic=True)
        b, state_b = loaded.predict(obs, state_b, deterministic=True)
        assert np.array_equal(a, expected) and np.array_equal(b, expected)


def test_errors_are_clear():
    policy = step_policy()
    with pytest.raises(IndexError, match="horizon - 1"):
        policy.component(HORIZON)
    with pytest.raises(ValueError, match="positive integer"):
        NonStationaryPolicy(OBS, ACT, lr, horizon=0)
    with pytest.raises(TypeError, match="not trained as a whole"):
        imitation_losses(policy, {"obs": torch.zeros(2, 2), "actions": torch.zeros(2).long()})
    with pytest.raises(ValueError, match="one integer time step per env"):
        policy.predict(np.zeros((2, 2), np.float32), (np.zeros(3, dtype=np.int64),))
