"""State cloning of Gymnasium envs: restore a snapshot, replay the same actions, same future."""

from __future__ import annotations

import pickle
import threading
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from dagger_gym.envs.cloning import (
    SupportsStateCloning,
    check_cloneable,
    get_env_state,
    set_env_state,
)
from dagger_gym.wrappers.clone_state import CloneState

CLASSIC_IDS = [
    "CartPole-v1",
    "Pendulum-v1",
    "MountainCar-v0",
    "MountainCarContinuous-v0",
    "Acrobot-v1",
]


def _actions(space: gym.Space[Any], count: int, seed: int) -> list[Any]:
    space.seed(seed)
    return [space.sample() for _ in range(count)]


def _rollout(env: gym.Env[Any, Any], actions: list[Any]) -> dict[str, np.ndarray]:
    """Step through ``actions`` until the episode ends, then reset without a seed."""
    observations, rewards, terminated, truncated = [], [], [], []
    for action in actions:
        observation, reward, term, trunc, _ = env.step(action)
        observations.append(observation)
        rewards.append(reward)
        terminated.append(term)
        truncated.append(trunc)
        if term or trunc:
            break
    # A reset without a seed draws from the env's generator: checks that it was restored.
    reset_observation, _ = env.reset()
    return {
        "observations": np.array(observations),
        "rewards": np.array(rewards),
        "terminated": np.array(terminated),
        "truncated": np.array(truncated),
        "reset_observation": reset_observation,
    }


def _assert_same(first: dict[str, np.ndarray], second: dict[str, np.ndarray]) -> None:
    for key, value in first.items():
        assert np.array_equal(value, second[key]), key


@pytest.mark.parametrize("env_id", CLASSIC_IDS)
def test_replay_after_restore_is_identical(env_id: str) -> None:
    env = CloneState(gym.make(env_id))
    env.reset(seed=3)
    for action in _actions(env.action_space, 5, seed=1):
        env.step(action)
    snapshot = env.get_state()
    actions = _actions(env.action_space, 40, seed=2)
    first = _rollout(env, actions)
    env.set_state(snapshot)
    second = _rollout(env, actions)
    _assert_same(first, second)
    env.set_state(snapshot)  # a snapshot can be restored again
    _assert_same(first, _rollout(env, actions))


@pytest.mark.parametrize("env_id", CLASSIC_IDS)
def test_replay_truncates_at_the_same_step(env_id: str) -> None:
    env = CloneState(gym.make(env_id, max_episode_steps=12))
    env.reset(seed=0)
    if isinstance(env.action_space, gym.spaces.Discrete):
        actions = [i % 2 for i in range(20)]  # keeps CartPole's pole up until the time limit
    else:
        actions = _actions(env.action_space, 20, seed=0)
    for action in actions[:7]:
        env.step(action)
    snapshot = env.get_state()
    first = _rollout(env, actions[7:])
    assert first["truncated"][-1] and len(first["truncated"]) == 5
    env.set_state(snapshot)
    _assert_same(first, _rollout(env, actions[7:]))


@pytest.mark.parametrize("env_id", CLASSIC_IDS)
def test_snapshot_is_unaffected_by_later_steps(env_id: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    snapshot = get_env_state(env)
    frozen = pickle.dumps(snapshot)
    state_before = np.array(env.unwrapped.state, copy=True)
    env.unwrapped.state[0] += 0.01  # in place: a shallow snapshot would see this
    for action in _actions(env.action_space, 10, seed=0):
        env.step(action)
    assert pickle.dumps(snapshot) == frozen
    set_env_state(env, snapshot)
    assert np.array_equal(env.unwrapped.state, state_before)
    assert env.get_wrapper_attr("_elapsed_steps") == 0
    env.unwrapped.state[0] += 0.01  # nor does it share arrays with the env it was restored into
    set_env_state(env, snapshot)
    assert np.array_equal(env.unwrapped.state, state_before)


@pytest.mark.parametrize("reset_target", [True, False])
def test_restore_into_another_env_built_alike(reset_target: bool) -> None:
    # Without the passive env checker: it refuses a first step() on an env never reset.
    source = gym.make("Acrobot-v1", disable_env_checker=True)
    source.reset(seed=5)
    source.step(1)
    snapshot = get_env_state(source)
    target = gym.make("Acrobot-v1", disable_env_checker=True)
    if reset_target:
        target.reset(seed=6)
    # Never reset: OrderEnforcing's reset flag comes from the snapshot, so step() is allowed.
    set_env_state(target, pickle.loads(pickle.dumps(snapshot)))
    actions = _actions(source.action_space, 30, seed=0)
    _assert_same(_rollout(source, actions), _rollout(target, actions))


def test_cloning_works_after_rendering() -> None:
    import pygame  # noqa: F401  (the test extra installs it: fail, don't skip, without it)

    env = CloneState(gym.make("CartPole-v1", render_mode="rgb_array"))
    env.reset(seed=0)
    env.render()  # creates pygame objects on the unwrapped env, which are not copied
    snapshot = env.get_state()
    actions = [0, 1] * 5
    first = _rollout(env, actions)
    env.set_state(snapshot)
    _assert_same(first, _rollout(env, actions))
    assert env.render().shape == (400, 600, 3)


@pytest.mark.parametrize("env_id", ["CartPole-v1", "Pendulum-v1"])
def test_vec_env_round_trip_through_env_method(env_id: str) -> None:
    vec_env = DummyVecEnv([lambda: CloneState(gym.make(env_id)) for _ in range(2)])
    vec_env.seed(0)
    vec_env.reset()
    actions = _actions(vec_env.action_space, 60, seed=0)
    batches = [np.array([a, b]) for a, b in zip(actions[::2], actions[1::2], strict=True)]
    for batch in batches[:3]:
        vec_env.step(batch)
    # Through pickle, as SubprocVecEnv would send the snapshots between processes.
    states = [pickle.loads(pickle.dumps(s)) for s in vec_env.env_method("get_state")]

    def run() -> list[tuple[np.ndarray, ...]]:
        # 27 steps of random CartPole include episode ends and auto-resets from the env's RNG.
        return [vec_env.step(batch)[:3] for batch in batches[3:]]

    first = run()
    for index, state in enumerate(states):
        vec_env.env_method("set_state", state, indices=[index])
    second = run()
    for (obs_1, rew_1, done_1), (obs_2, rew_2, done_2) in zip(first, second, strict=True):
        assert np.array_equal(obs_1, obs_2)
        assert np.array_equal(rew_1, rew_2)
        assert np.array_equal(done_1, done_2)
    if env_id == "CartPole-v1":
        assert any(done.any() for _, _, done in first)


class _CountingEnv(gym.Env[np.ndarray, int]):
    """A toy env implementing the protocol itself; its state is a counter."""

    observation_space = gym.spaces.Box(0.0, 100.0, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def __init__(self) -> None:
        self.count = 0
        self.get_calls = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.count = 0
        return np.array([0.0], np.float32), {}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.count += int(action) + 1
        return np.array([self.count], np.float32), float(self.count), False, False, {}

    def get_state(self) -> int:
        self.get_calls += 1
        return self.count

    def set_state(self, state: int) -> None:
        self.count = state


def test_a_layer_implementing_the_protocol_is_used_and_time_limit_restored() -> None:
    env = CloneState(gym.wrappers.TimeLimit(_CountingEnv(), max_episode_steps=4))
    assert isinstance(env.unwrapped, SupportsStateCloning)
    env.reset(seed=0)
    env.step(1)
    snapshot = env.get_state()
    assert env.unwrapped.get_calls == 1
    first = _rollout(env, [0, 1, 0, 1])
    assert len(first["rewards"]) == 3 and first["truncated"][-1]
    env.set_state(snapshot)
    _assert_same(first, _rollout(env, [0, 1, 0, 1]))


def test_uncloneable_env_raises_type_error_naming_the_fix() -> None:
    env = gym.make("CartPole-v1")
    env.unwrapped.lock = threading.Lock()
    with pytest.raises(TypeError, match=r"'lock'.*Implement get_state"):
        get_env_state(env)
    with pytest.raises(TypeError, match="SupportsStateCloning"):
        CloneState(env)
    with pytest.raises(TypeError, match="SupportsStateCloning"):
        check_cloneable(env)


def test_bad_inputs_raise_with_a_message() -> None:
    vec_env = DummyVecEnv([lambda: gym.make("CartPole-v1")])
    with pytest.raises(TypeError, match="env_method"):
        get_env_state(vec_env)  # type: ignore[arg-type]
    env = gym.make("CartPole-v1")
    with pytest.raises(TypeError, match="get_env_state"):
        set_env_state(env, {"state": 0})  # type: ignore[arg-type]
    snapshot = get_env_state(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="built the same way"):
        set_env_state(gym.make("CartPole-v1", disable_env_checker=True), snapshot)
