"""``DaggerGym/Highway-v0``: the API checkers, determinism, cloning, the IDM/MOBIL expert, render.

highway-env is imported plainly, not with ``pytest.importorskip``: CI installs the extra, and a
missing package must fail there rather than skip.
"""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import highway_env  # noqa: F401  (the optional extra; CI installs it)
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from highway_env.envs.common.observation import KinematicObservation
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from support import assert_same, drive, rollout

import dagger_gym.envs  # noqa: F401  (the other families)
from dagger_gym.envs.cloning import SupportsStateCloning
from dagger_gym.envs.highway import ACTIONS, HighwayEnv, registration
from dagger_gym.trainers import DAgger

registration.register()
ENV_ID = "DaggerGym/Highway-v0"


def test_passes_the_gymnasium_and_sb3_checkers():
    env = gym.make(ENV_ID)
    gymnasium_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    assert isinstance(env.unwrapped, SupportsStateCloning)
    assert env.observation_space == gym.spaces.Box(-1, 1, (25,), np.float32)
    assert env.action_space == gym.spaces.Discrete(5)
    assert ACTIONS == {"LANE_LEFT": 0, "IDLE": 1, "LANE_RIGHT": 2, "FASTER": 3, "SLOWER": 4}


def test_the_registered_horizon_is_the_envs_own():
    env = gym.make(ENV_ID)
    config = env.unwrapped._sim.config
    assert env.spec.max_episode_steps == config["duration"] * config["policy_frequency"] == 30


def test_a_seed_decides_the_episode():
    actions = np.random.default_rng(0).integers(5, size=12).tolist()
    first = rollout(gym.make(ENV_ID), actions, seed=5)
    assert_same(first, rollout(gym.make(ENV_ID), actions, seed=5))
    other = rollout(gym.make(ENV_ID), actions, seed=6)
    assert not np.array_equal(first[0][0], other[0][0])


def test_the_observation_is_highway_envs_kinematics_observation():
    env = gym.make(ENV_ID)
    reference = KinematicObservation(env.unwrapped._sim)  # highway-env's pandas version
    rng = np.random.default_rng(1)
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        np.testing.assert_array_equal(obs, reference.observe().reshape(-1))
        for _ in range(10):
            obs, _, terminated, truncated, _ = env.step(int(rng.integers(5)))
            np.testing.assert_array_equal(obs, reference.observe().reshape(-1))
            if terminated or truncated:
                break


def test_restoring_a_state_replays_the_same_future_many_times():
    env = gym.make(ENV_ID)
    env.reset(seed=3)
    env.step(ACTIONS["IDLE"])
    state = env.unwrapped.get_state()
    actions = np.random.default_rng(2).integers(5, size=8).tolist()

    def replay():
        out = []
        for action in actions:
            obs, reward, terminated, truncated, info = env.step(action)
            out.append((obs, reward, terminated, truncated, info.get("task_metrics")))
            if terminated or truncated:
                break
        return out

    first = replay()
    for _ in range(2):  # a snapshot survives being restored and stepped from
        env.unwrapped.set_state(state)
        second = replay()
        assert len(first) == len(second)
        for a, b in zip(first, second, strict=True):
            np.testing.assert_array_equal(a[0], b[0])
            assert a[1:] == b[1:]
    # The next episode's draw comes from the restored random generator too.
    env.unwrapped.set_state(state)
    replay()
    after_first = env.reset()[0]
    env.unwrapped.set_state(state)
    replay()
    np.testing.assert_array_equal(after_first, env.reset()[0])


def test_a_state_restores_into_another_env_built_the_same_way():
    source, target = gym.make(ENV_ID), gym.make(ENV_ID)
    source.reset(seed=4)
    target.reset(seed=9)
    target.unwrapped.set_state(source.unwrapped.get_state())
    for action in (ACTIONS["FASTER"], ACTIONS["LANE_LEFT"], ACTIONS["IDLE"]):
        np.testing.assert_array_equal(source.step(action)[0], target.step(action)[0])
    with pytest.raises(ValueError, match="same arguments"):
        gym.make(ENV_ID, lanes_count=4).unwrapped.set_state(source.unwrapped.get_state())
    with pytest.raises(ValueError, match="get_state"):
        target.unwrapped.set_state({"simulation": None})


def test_the_expert_reads_the_simulation_without_changing_it():
    actions = np.random.default_rng(3).integers(5, size=10).tolist()
    env = gym.make(ENV_ID)
    assert_same(rollout(env, actions, seed=7), rollout(env, actions, seed=7, expert_calls=True))
    env.reset(seed=7)
    label = env.unwrapped.expert_action()
    assert isinstance(label, int) and env.action_space.contains(label)


def test_the_expert_rarely_collides_where_cruising_does():
    env = gym.make(ENV_ID)
    seeds = (10, 11, 12)
    expert = [drive(env, lambda e: e.unwrapped.expert_action(), seed) for seed in seeds]
    cruise = [drive(env, lambda e: ACTIONS["IDLE"], seed) for seed in seeds]
    expert_collisions = sum(info["task_metrics"]["collisions"] for info in expert)
    cruise_collisions = sum(info["task_metrics"]["collisions"] for info in cruise)
    # Holding 25 m/s in one lane runs into slower traffic; IDM/MOBIL brakes and changes lanes.
    assert expert_collisions <= 1 < cruise_collisions
    assert all(info["task_metrics"]["mean_speed"] > 15.0 for info in expert)


def test_task_metrics_at_the_episode_end_only():
    env = gym.make(ENV_ID, duration=4)
    env.reset(seed=0)
    speeds, infos = [], []
    for _ in range(4):
        _, _, terminated, truncated, info = env.step(ACTIONS["SLOWER"])
        speeds.append(info["speed"])
        infos.append(info)
        if terminated or truncated:
            break
    assert truncated and not terminated
    assert all("task_metrics" not in info for info in infos[:-1])
    metrics = infos[-1]["task_metrics"]
    assert metrics["collisions"] == 0.0
    # Forward speed: the speed along the road, equal to the speed when driving straight.
    assert metrics["mean_speed"] == pytest.approx(np.mean(speeds), rel=1e-3)


def test_renders_a_frame_headless(monkeypatch):
    # highway-env alone draws nothing under the dummy video driver (an all-grey frame).
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (150, 600, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5  # road, lane marks, vehicles
    env.step(ACTIONS["FASTER"])
    assert not np.array_equal(frame, env.render())
    env.close()
    plain = gym.make(ENV_ID)
    plain.reset(seed=0)
    assert plain.render() is None


def test_bad_input_is_refused_with_a_message():
    with pytest.raises(ValueError, match="lanes_count"):
        HighwayEnv(lanes_count=0)
    with pytest.raises(ValueError, match="render_mode"):
        HighwayEnv(render_mode="rgb")
    env = HighwayEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="0..4"):
        env.step(5)
    with pytest.raises(ValueError, match="0..4"):
        env.step(1.5)
    with pytest.raises(ValueError, match="no reset options"):
        env.reset(options={"config": {}})


def test_without_highway_env_the_id_says_what_to_install():
    code = (
        "import sys; sys.modules['highway_env'] = None\n"  # makes `import highway_env` fail
        "import gymnasium as gym, dagger_gym\n"
        "from dagger_gym.envs.highway import registration\n"
        "registration.register()\n"
        "try:\n"
        "    gym.make('DaggerGym/Highway-v0')\n"
        "except ImportError as error:\n"
        "    print(error)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert 'pip install "dagger-gym[highway]"' in result.stdout


def test_dagger_runs_a_round_with_the_envs_expert():
    model = DAgger("MlpPolicy", ENV_ID, expert="env", steps_per_round=40, n_eval_episodes=1, seed=0)
    model.learn(40)
    assert len(model.round_history) == 1
    row = model.round_history[0]
    assert row["eval_collisions"] in (0.0, 1.0) and row["eval_mean_speed"] > 0.0
    # Round 1 (beta = 1) is driven by the expert, so the data are its labels on its states.
    assert len(model.dataset) == 40
    assert set(np.unique(model.dataset.actions).tolist()) <= set(range(5))
