"""The MuJoCo quadrotor tasks: checkers, determinism, cloning, experts, collisions, bad input.

MuJoCo is imported plainly, not with ``pytest.importorskip``: CI installs the extra, and a missing
package must fail there rather than skip.
"""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import mujoco  # noqa: F401  (the optional extra; CI installs it)
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from support import assert_same, drive, rollout

from dagger_gym.envs.cloning import SupportsStateCloning
from dagger_gym.envs.quadrotor import registration
from dagger_gym.envs.quadrotor.model import BODY_RADIUS

registration.register()
IDS = tuple(registration.IDS)
FOREST = "DaggerGym/QuadrotorForest-v0"


def random_actions(env, n, seed=0):
    env.action_space.seed(seed)
    return [env.action_space.sample() * 0.3 for _ in range(n)]


@pytest.mark.parametrize("env_id", IDS)
def test_passes_the_gymnasium_and_sb3_checkers(env_id):
    env = gym.make(env_id)
    gymnasium_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    assert isinstance(env.unwrapped, SupportsStateCloning)


@pytest.mark.parametrize("env_id", IDS)
def test_the_registered_horizon_is_the_envs_own(env_id):
    env = gym.make(env_id)
    assert env.spec.max_episode_steps == env.unwrapped.max_steps


def test_the_spaces_are_the_documented_ones():
    forest = gym.make(FOREST, n_rays=16)
    assert forest.action_space == gym.spaces.Box(-1, 1, (1,), np.float32)
    assert forest.observation_space == gym.spaces.Box(-1, 1, (23,), np.float32)
    obs, _ = forest.reset(seed=0)
    y = forest.unwrapped.sim.position[1]  # the start's lateral offset, uniform in [-1, 1] m
    assert obs[-1] == pytest.approx(y / forest.unwrapped.corridor_half_width, abs=1e-6)
    assert y != 0.0
    hover = gym.make("DaggerGym/QuadrotorHover-v0")
    assert hover.action_space == gym.spaces.Box(-1, 1, (4,), np.float32)
    assert hover.observation_space.shape == (18,)


@pytest.mark.parametrize("env_id", IDS)
def test_a_seed_decides_the_episode(env_id):
    env = gym.make(env_id)
    actions = random_actions(env, 60)
    assert_same(rollout(env, actions, seed=3), rollout(env, actions, seed=3))
    other = rollout(env, actions, seed=4)
    assert not np.array_equal(rollout(env, actions, seed=3)[0][0], other[0][0])


@pytest.mark.parametrize("env_id", IDS)
def test_restoring_a_state_replays_the_same_future_many_times(env_id):
    env = gym.make(env_id)
    actions = random_actions(env, 120, seed=1)
    env.reset(seed=5)
    for action in actions[:30]:
        env.step(action)
    state = env.unwrapped.get_state()
    futures = []
    for _ in range(2):
        env.unwrapped.set_state(state)
        future = []
        for action in actions[30:]:
            obs, reward, terminated, truncated, _ = env.step(action)
            future.append((obs, reward, terminated, truncated))
            if terminated or truncated:
                break
        futures.append(future)
        env.reset(seed=99)  # a different episode in between: the snapshot must not depend on it
    assert len(futures[0]) > 10
    assert_same(futures[0], futures[1])
    # Into a fresh env built the same way (the forest's trees travel with the state).
    fresh = gym.make(env_id)
    fresh.reset(seed=0)
    fresh.unwrapped.set_state(state)
    replay = [fresh.step(a)[:4] for a in actions[30 : 30 + len(futures[0])]]
    assert_same(futures[0], replay)


def test_restoring_keeps_the_random_stream_of_the_next_reset():
    env = gym.make(FOREST)
    env.reset(seed=2)
    state = env.unwrapped.get_state()
    first = env.reset()[0]
    env.unwrapped.set_state(state)
    np.testing.assert_array_equal(env.reset()[0], first)


@pytest.mark.parametrize("env_id", IDS)
def test_the_expert_succeeds_where_doing_nothing_fails(env_id):
    env = gym.make(env_id)
    expert = [
        drive(env, lambda e: e.unwrapped.expert_action(), seed)["task_metrics"] for seed in range(3)
    ]
    assert all(m["success"] == 1.0 for m in expert)
    idle = drive(env, lambda e: np.zeros(e.action_space.shape, np.float32) - 0.5, 0)
    assert idle["task_metrics"]["success"] == 0.0


def test_flying_straight_into_a_tree_is_a_collision_that_ends_the_episode():
    env = gym.make(FOREST, n_trees=1, min_gap=0.5, forest_length=8.0)
    env.reset(seed=0)
    tree = env.unwrapped.trees[0]
    env.unwrapped.sim.data.qpos[1] = tree[1]  # on the tree's line, flying straight at it
    steps, info, terminated = 0, {}, False
    while not terminated:
        _, reward, terminated, truncated, info = env.step(np.zeros(1, np.float32))
        steps += 1
        assert not truncated
    position = env.unwrapped.sim.position
    assert info["collided"] and reward < 0
    assert np.hypot(*(position[:2] - tree)) < env.unwrapped.tree_radius + BODY_RADIUS
    metrics = info["task_metrics"]
    assert metrics["collisions"] == 1.0 and metrics["success"] == 0.0
    assert metrics["distance_per_collision"] == pytest.approx(metrics["distance"])
    assert 0 < metrics["distance"] < tree[0]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1, np.float32))


def test_the_rangefinders_see_the_tree_ahead():
    env = gym.make(FOREST, n_trees=1, min_gap=0.5, n_rays=5, fan_angle=60.0)
    env.reset(seed=0)
    tree = env.unwrapped.trees[0]
    env.unwrapped.set_state(env.unwrapped.get_state())  # recomputes sensors after the move below
    env.unwrapped.sim.data.qpos[:2] = (tree[0] - 3.0, tree[1])
    state = env.unwrapped.get_state()
    env.unwrapped.set_state(state)
    obs = env.unwrapped._observe()
    expected = (3.0 - env.unwrapped.tree_radius) / env.unwrapped.max_range
    assert obs[2] == pytest.approx(expected, abs=1e-3)  # the middle ray, straight ahead
    assert obs[0] == 1.0 and obs[4] == 1.0  # +-30 degrees miss a single tree 3 m ahead


def test_discrete_lateral_commands_evenly_spaced_velocities():
    discrete = gym.make(FOREST, discrete_lateral=5)
    assert discrete.action_space == gym.spaces.Discrete(5)
    gymnasium_check_env(discrete.unwrapped, skip_render_check=True)
    sb3_check_env(discrete.unwrapped, warn=False)
    continuous = gym.make(FOREST)
    indices = [0, 4, 2, 1, 3] * 12
    levels = np.linspace(-1.0, 1.0, 5)
    # Action k flies as the continuous command -1 + 2k / (K - 1) does.
    assert_same(
        rollout(discrete, [np.int64(k) for k in indices], seed=7),
        rollout(continuous, [np.array([levels[k]], np.float32) for k in indices], seed=7),
    )


def test_the_discrete_expert_labels_the_value_nearest_its_command():
    discrete = gym.make(FOREST, discrete_lateral=7)
    continuous = gym.make(FOREST)
    levels = np.linspace(-1.0, 1.0, 7)
    discrete.reset(seed=3)
    continuous.reset(seed=3)
    labels = []
    for _ in range(400):
        label = discrete.unwrapped.expert_action()
        command = float(continuous.unwrapped.expert_action()[0])
        assert discrete.action_space.contains(label)
        assert int(label) == int(np.argmin(np.abs(levels - command)))
        labels.append(int(label))
        # Both fly the continuous expert, so that they visit the same states.
        *_, terminated, truncated, _ = continuous.step(np.array([command], np.float32))
        if terminated or truncated:
            break
        discrete.unwrapped.set_state(continuous.unwrapped.get_state())
    assert len(set(labels)) >= 3  # it steers around trees, not only straight ahead
    flown = [
        drive(discrete, lambda e: e.unwrapped.expert_action(), seed)["task_metrics"]
        for seed in range(3)
    ]
    assert all(m["success"] == 1.0 for m in flown)


def test_aggrevate_and_searn_train_on_the_discrete_forest():
    import torch

    from dagger_gym.trainers import SEARN, AggreVaTe

    torch.set_num_threads(1)
    for algo, kwargs in (
        (AggreVaTe, {"sample_probability": 0.05, "rollout_horizon": 10}),
        (SEARN, {"cost_estimate": "expert"}),
    ):
        env = gym.make(FOREST, discrete_lateral=5, n_rays=8)
        model = algo(
            "MlpPolicy", env, steps_per_round=100, n_eval_episodes=0, seed=0, **kwargs
        ).learn(200)
        assert model.round_history[-1]["expert_labels"] > 0
        action, _ = model.predict(env.reset(seed=0)[0])
        assert env.action_space.contains(np.int64(np.asarray(action).item()))


def test_renders_top_down_frames():
    for env_id in (FOREST, "DaggerGym/QuadrotorHover-v0"):
        env = gym.make(env_id, render_mode="rgb_array")
        env.reset(seed=0)
        frame = env.render()
        assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
        assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 3


@pytest.mark.parametrize(
    ("env_id", "kwargs", "message"),
    [
        (FOREST, {"forward_speed": 0}, "forward_speed"),
        (FOREST, {"max_lateral_speed": -1.0}, "max_lateral_speed"),
        (FOREST, {"n_rays": 0}, "n_rays"),
        (FOREST, {"fan_angle": 400}, "fan_angle"),
        (FOREST, {"forest_length": 3}, "forest_length"),
        (FOREST, {"render_mode": "ansi"}, "render_mode"),
        (FOREST, {"discrete_lateral": 1}, "discrete_lateral"),
        (FOREST, {"discrete_lateral": 2.5}, "discrete_lateral"),
        (FOREST, {"discrete_lateral": True}, "discrete_lateral"),
        ("DaggerGym/QuadrotorHover-v0", {"max_steps": 0}, "max_steps"),
        ("DaggerGym/QuadrotorHover-v0", {"task": "hovr"}, "task"),
        ("DaggerGym/QuadrotorWaypoints-v0", {"n_waypoints": 1.5}, "n_waypoints"),
    ],
)
def test_bad_arguments_are_refused_with_a_message(env_id, kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make(env_id, **kwargs)


def test_bad_actions_and_states_are_refused():
    env = gym.make(FOREST)
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.step(np.zeros(1))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan], np.float32))
    with pytest.raises(ValueError, match="get_state"):
        env.unwrapped.set_state({"sim": None})
    with pytest.raises(ValueError, match="no reset options"):
        env.reset(options={"trees": 3})
    discrete = gym.make(FOREST, discrete_lateral=5)
    discrete.reset(seed=0)
    for action in (5, -1, 0.5, np.array([1, 2])):
        with pytest.raises(ValueError, match="discrete_lateral=5"):
            discrete.step(action)
    other = gym.make(FOREST, n_trees=10)
    other.reset(seed=0)
    with pytest.raises(ValueError, match="same arguments"):
        env.unwrapped.set_state(other.unwrapped.get_state())


def test_without_mujoco_the_id_says_what_to_install():
    code = (
        "import sys; sys.modules['mujoco'] = None\n"  # makes `import mujoco` fail
        "import gymnasium as gym\n"
        "from dagger_gym.envs.quadrotor import registration\n"
        "registration.register()\n"
        "try:\n"
        "    gym.make('DaggerGym/QuadrotorForest-v0')\n"
        "except ImportError as error:\n"
        "    print(error)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert 'pip install "dagger-gym[mujoco]"' in result.stdout
