"""DaggerGym/Kart-v0: API conformance, determinism, cloning, the expert, rendering, batching."""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.vec_env import DummyVecEnv
from support import assert_same

from dagger_gym.envs.kart import KartEnv, make_track, registration
from dagger_gym.envs.kart.vector import KartVecEnv, KartVectorEnv

registration.register()
KART = "DaggerGym/Kart-v0"


def run(env, actions):
    """Step ``env`` through ``actions``; returns (obs, reward, terminated, truncated, falls)."""
    out = []
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs.copy(), reward, terminated, truncated, info["falls"]))
        if terminated or truncated:
            break
    return out


def random_actions(n, seed=0):
    return list(np.random.default_rng(seed).uniform(-1, 1, (n, 1)).astype(np.float32))


def expert_lap(env, seed):
    env.reset(seed=seed)
    while True:
        _, _, terminated, truncated, info = env.step(env.unwrapped.expert_action())
        if terminated or truncated:
            return terminated, info


def test_checkers_pass():
    env = gym.make(KART)
    gymnasium_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (19, 25, 3) and obs.dtype == np.uint8  # (height, width, channels)


def test_the_registered_horizon_is_the_envs_own():
    env = gym.make(KART)
    assert env.spec.max_episode_steps == env.unwrapped.race.config.max_steps == 2000
    venv = gym.make_vec(KART, num_envs=2, vectorization_mode="vector_entry_point")
    assert venv.unwrapped.max_episode_steps == 2000
    assert KartVecEnv(venv.unwrapped).get_attr("spec")[0].max_episode_steps == 2000


def test_make_vec_applies_the_time_limit_as_make_does():
    limit = {"max_episode_steps": 10, "max_steps": 40}
    venv = gym.make_vec(KART, num_envs=2, vectorization_mode="vector_entry_point", **limit)
    singles = [gym.make(KART, **limit) for _ in range(2)]
    observations, _ = venv.reset(seed=5)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(env.reset(seed=5 + i)[0], observations[i])
    for step in range(12):
        actions = np.stack([env.unwrapped.expert_action() for env in singles])
        observations, rewards, terminated, truncated, _ = venv.step(actions)
        for i, env in enumerate(singles):
            obs, reward, term, trunc, _ = env.step(actions[i])
            assert (reward, term, trunc) == (rewards[i], terminated[i], truncated[i])
            assert trunc == (step == 9)
            if term or trunc:
                obs, _ = env.reset()
            np.testing.assert_array_equal(obs, observations[i])
    with pytest.raises(ValueError, match="max_episode_steps"):
        KartVectorEnv(2, max_episode_steps=0)


def test_image_size_and_grayscale_arguments():
    env = KartEnv(image_size=(32, 24), grayscale=True)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (24, 32, 1) and env.observation_space.contains(obs)
    with pytest.raises(ValueError, match="width, height"):
        KartEnv(image_size=(25,))
    with pytest.raises(ValueError, match="horizon"):
        KartEnv(image_size=(10, 40))


def test_same_seed_same_episode_and_other_seed_differs():
    actions = random_actions(300)
    a, b, c = (KartEnv() for _ in range(3))
    a.reset(seed=5), b.reset(seed=5), c.reset(seed=6)
    first, second, other = run(a, actions), run(b, actions), run(c, actions)
    assert_same(first, second)
    assert not np.array_equal(first[0][0], other[0][0])


def test_restoring_a_state_replays_the_same_future_with_falls():
    env = KartEnv()
    env.reset(seed=3)
    run(env, random_actions(20, seed=1))
    state = env.get_state()
    actions = random_actions(400, seed=2)  # random steering falls off the road
    first = run(env, actions)
    env.set_state(state)
    assert_same(first, run(env, actions))
    assert first[-1][4] > 0, "the replayed future should include falls"
    with pytest.raises(ValueError, match="get_state"):
        env.set_state({"kart": 1})


def test_a_fall_is_counted_and_the_kart_put_back_on_the_road():
    env = KartEnv(steering_noise=0.0)
    env.reset(seed=0)
    for _ in range(200):
        _, reward, _, _, info = env.step(np.array([1.0], np.float32))
        if info["fell"]:
            break
    assert info["fell"] and info["falls"] == 1
    assert reward < 0, "a fall puts the kart back behind the fall point"
    race = env.race
    assert abs(race.positions[0] - env.track.points[race.indices[0]]) < 1e-9


@pytest.mark.parametrize("seed", [0, 1])
def test_expert_completes_a_lap_without_falls(seed):
    env = KartEnv()
    terminated, info = expert_lap(env, seed)
    assert terminated, "the expert should finish the lap within the step limit"
    assert info["task_metrics"]["falls_per_lap"] <= 0.05
    assert info["task_metrics"]["weight"] == 1.0


def test_another_track_seed_makes_another_closed_track():
    track, other = make_track(0), make_track(1)
    assert track.points.shape != other.points.shape or not np.allclose(track.points, other.points)
    gaps = np.abs(np.diff(np.append(track.points, track.points[0])))
    assert gaps.max() < 2 * track.spacing, "the centre line must be closed and evenly sampled"
    env = KartEnv(track_seed=1)
    assert expert_lap(env, 0)[1]["task_metrics"]["falls_per_lap"] <= 0.05


@pytest.mark.slow
def test_expert_falls_per_lap_over_20_laps():
    env = KartEnv()
    falls = sum(expert_lap(env, seed)[1]["falls"] for seed in range(20))
    assert falls / 20 <= 0.05


def test_truncation_reports_falls_per_lap_weighted_by_the_lap_fraction():
    env = KartEnv(max_steps=50)
    env.reset(seed=0)
    for _ in range(50):
        *_, terminated, truncated, info = env.step(np.array([1.0], np.float32))
    assert truncated and not terminated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.0], np.float32))
    metrics = info["task_metrics"]
    assert metrics["falls_per_lap"] * metrics["weight"] == pytest.approx(info["falls"])


def test_render_shapes_and_a_frame_that_is_not_blank():
    env = KartEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.shape[0] >= 19 * 8 and frame.shape[1] > 25 * 8
    assert frame.std() > 20
    assert env.reset(seed=0)[0].std() > 10, "the camera image should show road edges"
    assert KartEnv().render() is None


def test_human_mode_opens_a_window_headless(monkeypatch):
    monkeypatch.setitem(os.environ, "SDL_VIDEODRIVER", "dummy")
    env = KartEnv(render_mode="human")
    env.reset(seed=0)
    env.metadata = {**env.metadata, "render_fps": 1000}
    env.step(env.expert_action())
    assert env._renderer._window is not None
    env.close()


@pytest.mark.parametrize("num_envs", [3, 10])  # 10 karts use the packed lookup table
def test_batched_env_equals_single_envs_step_for_step(num_envs):
    venv = gym.make_vec(KART, num_envs=num_envs, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, KartVectorEnv)
    singles = [KartEnv(max_steps=120) for _ in range(num_envs)]
    venv = KartVectorEnv(num_envs, max_steps=120)
    observations, _ = venv.reset(seed=11)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(env.reset(seed=11 + i)[0], observations[i])
    rng = np.random.default_rng(0)
    ends = 0
    for step in range(300):
        if step % 2:
            actions = np.stack([env.expert_action() for env in singles])
        else:
            actions = rng.uniform(-1, 1, (num_envs, 1)).astype(np.float32)
        observations, rewards, terminated, truncated, infos = venv.step(actions)
        for i, env in enumerate(singles):
            obs, reward, term, trunc, info = env.step(actions[i])
            if term or trunc:
                ends += 1
                np.testing.assert_array_equal(infos["final_obs"][i], obs)
                final = infos["final_info"]["task_metrics"]["falls_per_lap"][i]
                assert final == info["task_metrics"]["falls_per_lap"]
                obs, _ = env.reset()
            np.testing.assert_array_equal(obs, observations[i])
            assert (reward, term, trunc) == (rewards[i], terminated[i], truncated[i])
            assert info["falls"] == infos["falls"][i] or term or trunc
    assert ends >= num_envs, "the comparison should cross automatic resets"


def test_sb3_vecenv_matches_a_dummy_vecenv_and_answers_the_trainers():
    kart_venv = KartVecEnv.make(4, max_steps=80)
    dummy = DummyVecEnv([lambda: KartEnv(max_steps=80) for _ in range(4)])
    kart_venv.seed(2), dummy.seed(2)
    np.testing.assert_array_equal(kart_venv.reset(), dummy.reset())
    assert kart_venv.reset_infos[0]["falls"] == 0
    assert kart_venv.get_attr("spec")[0].id == KART
    assert kart_venv.env_is_wrapped(gym.Wrapper) == [False] * 4
    for _ in range(80):  # the 80th step truncates every kart
        labels = np.stack(kart_venv.env_method("expert_action"))
        np.testing.assert_array_equal(labels, np.stack(dummy.env_method("expert_action")))
        obs, rewards, dones, infos = kart_venv.step(labels)
        obs2, rewards2, dones2, infos2 = dummy.step(labels)
        np.testing.assert_array_equal(obs, obs2)
        np.testing.assert_array_equal(rewards, rewards2)
        np.testing.assert_array_equal(dones, dones2)
    assert dones.all() and "terminal_observation" in infos[0] and "task_metrics" in infos[0]
    state = kart_venv.env_method("get_state", indices=[1])[0]
    first = [kart_venv.step(np.zeros((4, 1)))[0][1].copy() for _ in range(5)]
    kart_venv.env_method("set_state", state, indices=[1])
    np.testing.assert_array_equal(first, [kart_venv.step(np.zeros((4, 1)))[0][1] for _ in range(5)])
    obs, info = kart_venv.env_method("reset", indices=[0])[0]
    assert obs.shape == (19, 25, 3) and info["falls"] == 0


def test_dagger_runs_on_the_batched_vecenv():
    from dagger_gym.trainers import DAgger

    venv = KartVecEnv.make(8, max_steps=64)
    model = DAgger("MlpPolicy", venv, expert="env", steps_per_round=256, n_eval_episodes=0)
    model.learn(256)
    actions, _ = model.predict(venv.reset(), deterministic=True)
    assert actions.shape == (8, 1)


def test_linear_ridge_policy_fits_the_expert_on_pixels():
    from dagger_gym.trainers import BC

    model = BC(
        "LinearPolicy",
        KartVecEnv.make(8),
        expert="env",
        steps_per_round=2000,
        n_eval_episodes=0,
        policy_kwargs={"loss": "ridge"},
        learner="convex_ftl",
    )
    model.learn(2000)
    env = KartEnv()
    obs, _ = env.reset(seed=123)
    errors, labels = [], []
    for _ in range(300):
        label = env.expert_action()
        action, _ = model.predict(obs, deterministic=True)
        errors.append(float(action[0] - label[0]))
        labels.append(float(label[0]))
        obs, *_ = env.step(label)
    assert np.mean(np.square(errors)) < 0.5 * np.var(labels), "ridge should explain the labels"


@pytest.mark.parametrize("levels", [3, 5])  # values exact in float32
def test_discrete_steering_steers_the_listed_values_and_labels_the_nearest(levels):
    discrete, continuous = KartEnv(discrete_steering=levels), KartEnv()
    assert discrete.action_space == gym.spaces.Discrete(levels)
    steering = np.linspace(-1.0, 1.0, levels)
    discrete.reset(seed=4), continuous.reset(seed=4)
    for step in range(150):
        label = discrete.expert_action()
        command = continuous.expert_action()[0]
        assert discrete.action_space.contains(label)
        assert np.abs(steering - command).argmin() == label, "the label is the nearest value"
        action = step % levels
        first = discrete.step(action)
        second = continuous.step(np.array([steering[action]], np.float32))
        np.testing.assert_array_equal(first[0], second[0])
        assert first[1:4] == second[1:4]
    with pytest.raises(ValueError, match="integer in 0"):
        discrete.step(levels)
    with pytest.raises(ValueError, match="discrete_steering"):
        KartEnv(discrete_steering=1)


def test_discrete_steering_expert_and_batched_env():
    env = KartEnv(discrete_steering=7)
    terminated, info = expert_lap(env, 0)
    assert terminated and info["task_metrics"]["falls_per_lap"] <= 0.05
    venv = KartVecEnv.make(3, discrete_steering=7, max_steps=40)
    singles = [KartEnv(discrete_steering=7, max_steps=40) for _ in range(3)]
    venv.seed(1)
    observations = venv.reset()
    for i, single in enumerate(singles):
        np.testing.assert_array_equal(single.reset(seed=1 + i)[0], observations[i])
    for _ in range(39):  # the 40th step would restart the batched karts
        labels = np.stack(venv.env_method("expert_action"))
        assert labels.shape == (3,) and labels.dtype == np.int64
        observations, *_ = venv.step(labels)
        for i, single in enumerate(singles):
            obs, *_ = single.step(labels[i])
            np.testing.assert_array_equal(obs, observations[i])


def test_min_bend_radius_bounds_the_bends_and_is_checked():
    wide = KartEnv(min_bend_radius=20.0).track
    tight = KartEnv().track
    assert 1.0 / np.abs(wide.curvatures).max() > 1.0 / np.abs(tight.curvatures).max()
    assert np.abs(wide.curvatures).max() * 20.0 < 1.2
    with pytest.raises(ValueError, match="min_bend_radius"):
        KartEnv(min_bend_radius=3.0)


@pytest.mark.slow
def test_supervised_learning_falls_where_dagger_learns_to_recover():
    """The task's purpose (reference Figure 7): a ridge policy trained on the expert's laps
    alone keeps falling; trained on its own laps labelled by the expert, it stops falling."""
    from dagger_gym.trainers import BC, DAgger

    falls = {}
    for trainer in (BC, DAgger):
        model = trainer(
            "LinearPolicy",
            gym.make(KART),
            expert="env",
            steps_per_round=2000,
            round_ends="episode",
            learner="convex_ftl",
            n_eval_episodes=4,
            policy_kwargs={"loss": "ridge", "l2": 1e-3},
            seed=0,
        )
        model.learn(3000)  # three laps
        falls[trainer.__name__] = model.round_history[-1]["eval_falls_per_lap"]
    assert falls["BC"] >= 1.0, f"supervised learning should keep falling: {falls}"
    assert falls["DAgger"] <= 0.5 * falls["BC"], f"DAgger should fall far less: {falls}"
