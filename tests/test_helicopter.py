"""The helicopter ``DaggerGym/HelicopterHover-v0`` / ``-Funnel-v0``: API, model, expert, batch."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from dagger_gym.control import dlqr
from dagger_gym.envs.helicopter import (
    FAILURE_STEP_COST,
    HelicopterBatch,
    HelicopterEnv,
    registration,
)
from dagger_gym.envs.helicopter.dynamics import CONTROL_GAIN, GRAVITY, TAIL_ROTOR_SIDE_THRUST

registration.register()
IDS = ["DaggerGym/HelicopterHover-v0", "DaggerGym/HelicopterFunnel-v0"]


def _rollout(env: gym.Env, perturbations: np.ndarray) -> list:
    """Steps of the expert's action plus each perturbation, until the episode ends."""
    out = []
    for perturbation in perturbations:
        obs, reward, terminated, truncated, info = env.step(
            env.unwrapped.expert_action() + perturbation
        )
        out.append((obs.copy(), reward, terminated, truncated, info["cost"]))
        if terminated or truncated:
            break
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_the_registered_horizon_is_the_envs_own(env_id):
    env = gym.make(env_id)
    assert env.spec.max_episode_steps == env.unwrapped.horizon


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("delay", [0, 2])
def test_env_passes_the_gymnasium_and_sb3_checkers(env_id, delay):
    env = gym.make(env_id, delay=delay).unwrapped
    gymnasium_check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=False)
    assert env.observation_space.shape == (12 + 4 * delay,)
    env.reset(seed=0)
    assert env.action_space.contains(env.expert_action())


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_trajectory_and_another_seed_differs(env_id):
    actions = np.random.default_rng(0).uniform(-0.05, 0.05, (30, 4))

    def run(seed):
        env = gym.make(env_id)
        env.reset(seed=seed)
        return _rollout(env, actions)

    first, second, other = run(4), run(4), run(5)
    assert len(first) == len(second) == 30
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:] == b[1:]
    assert not np.allclose(first[-1][0], other[-1][0])


@pytest.mark.parametrize("env_id", IDS)
def test_restoring_a_state_replays_the_same_future(env_id):
    env = gym.make(env_id, delay=1)
    env.reset(seed=3)
    for _ in range(5):
        env.step(env.unwrapped.expert_action())
    state = env.unwrapped.get_state()
    actions = np.random.default_rng(1).uniform(-0.2, 0.2, (20, 4))
    first = _rollout(env, actions)
    env.unwrapped.set_state(state)
    second = _rollout(env, actions)
    env.unwrapped.set_state(state)
    np.testing.assert_array_equal(env.unwrapped.expert_action(), env.unwrapped.expert_action())
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:] == b[1:]


def test_hover_trim_is_the_closed_form_and_a_fixed_point_without_noise():
    env = gym.make("DaggerGym/HelicopterHover-v0", noise_scale=0.0).unwrapped
    obs, _ = env.reset(seed=0)
    x_ref, u_ref = env.target(0)
    roll = math.asin(-TAIL_ROTOR_SIDE_THRUST / GRAVITY)  # the side thrust balanced by gravity
    np.testing.assert_allclose(x_ref[9:], [roll, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(u_ref, [0, 0, 0, GRAVITY * math.cos(roll) / -CONTROL_GAIN[3]])
    np.testing.assert_allclose(obs, x_ref, atol=1e-15)
    for _ in range(env.horizon):
        obs, _, terminated, truncated, info = env.step(u_ref)
        np.testing.assert_allclose(obs, x_ref, atol=1e-12)
        assert info["cost"] < 1e-20
    assert truncated and not terminated and info["task_metrics"]["cost"] < 1e-18


@pytest.mark.parametrize("delay", [0, 1])
def test_funnel_target_is_a_trajectory_of_the_noise_free_simulator(delay):
    env = gym.make("DaggerGym/HelicopterFunnel-v0", noise_scale=0.0, delay=delay).unwrapped
    env.reset(seed=0)
    start, _ = env.target(0)
    end, _ = env.target(env.horizon)
    # The funnel: nose-in circling that climbs and widens (NED position, metres).
    assert abs(np.hypot(*start[3:5]) - 4.0) < 0.05 and np.hypot(*end[3:5]) > 9.5
    assert end[5] < start[5] - 5.0
    for t in range(env.horizon):
        obs, _, _, truncated, _ = env.step(env.target(t)[1])
        np.testing.assert_allclose(obs, env.target(t + 1)[0], atol=1e-9)
    assert truncated


@pytest.mark.parametrize("task", ["hover", "funnel"])
def test_linearize_predicts_the_noise_free_step_near_the_target(task):
    env = gym.make(IDS[task == "funnel"], noise_scale=0.0).unwrapped
    env.reset(seed=0)
    for t in range(3):
        env.step(env.target(t)[1])
    A, B, c = env.linearize()
    x_ref, u_ref = env.target()
    state = env.get_state()
    du = np.array([0.02, -0.01, 0.015, 0.01])
    obs, *_ = env.step(u_ref + du)
    predicted = A @ x_ref + B @ (u_ref + du) + c
    error = np.abs(obs - predicted).max()
    assert error < 1e-4 < np.abs(obs - env.target(4)[0]).max()
    env.set_state(state)
    np.testing.assert_allclose(A @ x_ref + B @ u_ref + c, env.target(4)[0], atol=1e-9)


def test_hover_expert_is_dlqr_on_the_linearisation():
    env = gym.make("DaggerGym/HelicopterHover-v0").unwrapped
    env.reset(seed=0)
    A, B, _ = env.linearize(0)
    gain, _ = dlqr(A, B, np.eye(12), np.eye(4))
    x_ref, u_ref = env.target(0)
    for _ in range(5):
        env.step(env.expert_action())
    expected = np.clip(u_ref - gain @ (env.unwrapped._obs - x_ref), -1, 1)
    np.testing.assert_allclose(env.expert_action(), expected, atol=1e-6)


@pytest.mark.parametrize("task", ["hover", "funnel"])
@pytest.mark.parametrize("delay", [0, 1])
def test_expert_never_fails_in_noisy_episodes(task, delay):
    batch = HelicopterBatch(64, task, noise_scale=1.0, delay=delay, seed=7)
    batch.reset()
    for _ in range(batch.horizon):
        _, cost, terminated, info = batch.step(batch.expert_actions())
    assert not terminated.any()
    assert info["truncated"] and np.all(np.isfinite(info["episode_cost"]))
    # Noise costs something; the expert keeps it to well under one failed step's cost.
    assert 0 < info["episode_cost"].max() < 0.01 * FAILURE_STEP_COST


@pytest.mark.parametrize("task", ["hover", "funnel"])
def test_batch_of_one_agrees_with_the_single_env_step_by_step(task):
    env = gym.make(IDS[task == "funnel"], delay=1).unwrapped
    batch = HelicopterBatch(1, task, delay=1, seed=11)
    obs = env.reset(seed=11)[0]
    np.testing.assert_allclose(batch.reset()[0], obs, atol=1e-14)
    actions = np.random.default_rng(2).uniform(-0.1, 0.1, (env.horizon, 4))
    for action in actions:
        action = action + env.expert_action()
        np.testing.assert_allclose(batch.expert_actions()[0], env.expert_action(), atol=1e-6)
        obs, reward, terminated, truncated, info = env.step(action.astype(np.float32))
        batch_obs, cost, batch_terminated, batch_info = batch.step(action.astype(np.float32)[None])
        np.testing.assert_allclose(batch_obs[0], obs, rtol=1e-12, atol=1e-12)
        assert cost[0] == pytest.approx(info["cost"], rel=1e-10, abs=1e-14)
        assert batch_terminated[0] == terminated and batch_info["truncated"] == truncated
    assert batch_info["task_metrics"][0]["cost"] == pytest.approx(info["task_metrics"]["cost"])


def test_a_delayed_action_takes_effect_delay_steps_later():
    def physical_states(delay):
        env = gym.make("DaggerGym/HelicopterHover-v0", noise_scale=0.0, delay=delay).unwrapped
        obs, _ = env.reset(seed=0)
        trim = env.target(0)[1]
        kick = trim + np.array([0.3, 0.0, 0.0, 0.0])
        states = [obs[:12]]
        for t in range(8):
            obs, *_ = env.step(kick if t == 0 else trim)
            states.append(obs[:12])
        return np.array(states)

    undelayed, delayed = physical_states(0), physical_states(2)
    np.testing.assert_allclose(delayed[:3], np.repeat(undelayed[:1], 3, axis=0), atol=1e-12)
    assert np.abs(delayed[3] - delayed[2]).max() > 1e-3
    np.testing.assert_allclose(delayed[2:], undelayed[:-2], atol=1e-12)


def test_failure_ends_the_episode_with_the_large_cost():
    env = gym.make("DaggerGym/HelicopterHover-v0", noise_scale=0.0).unwrapped
    env.reset(seed=0)
    total, steps = 0.0, 0
    for _ in range(env.horizon):
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 1.0, 1.0, -1.0]))
        total += info["cost"]
        steps += 1
        assert reward == -info["cost"]
        if terminated:
            break
    assert terminated and not truncated and steps < 10
    assert info["cost"] == pytest.approx(FAILURE_STEP_COST * (env.horizon - steps + 1))
    assert info["task_metrics"] == {"cost": pytest.approx(total), "failed": True}
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(4))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"task": "hoverr"}, "task must be 'hover' or 'funnel'"),
        ({"delay": -1}, "delay must be a non-negative integer"),
        ({"delay": 1.5}, "delay must be a non-negative integer"),
        ({"noise_scale": -0.5}, "noise_scale must be a finite number >= 0"),
        ({"wind": (1.0,)}, r"wind is \(north, east\)"),
        ({"horizon": 0}, "horizon must be a positive integer"),
    ],
)
def test_bad_arguments_raise_with_the_fix(kwargs, match):
    from dagger_gym.envs.helicopter import HelicopterEnv

    with pytest.raises(ValueError, match=match):
        HelicopterEnv(**kwargs)
    batch_kwargs = dict(kwargs)
    with pytest.raises(ValueError, match=match):
        HelicopterBatch(2, **batch_kwargs)


def test_bad_actions_and_calls_raise_clearly():
    env = gym.make("DaggerGym/HelicopterHover-v0").unwrapped
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(4))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="4 numbers"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, np.nan, 0.0, 0.2]))
    with pytest.raises(ValueError, match="0 <= t <= 99"):
        env.linearize(100)
    with pytest.raises(ValueError, match="positive integer"):
        HelicopterBatch(0)
    batch = HelicopterBatch(3, seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        batch.step(np.zeros((3, 4)))
    batch.reset()
    with pytest.raises(ValueError, match=r"shape \(3, 4\)"):
        batch.step(np.zeros((2, 4)))


# --- Starting at step t (the exploration distribution nu_t of §4.3) -----------------------------


@pytest.mark.parametrize("delay", [0, 2])
def test_reset_at_step_t_from_a_state_replays_the_tail_of_the_episode(delay):
    # Without noise the noise states stay zero, so the state at step t is the whole future.
    actions = np.random.default_rng(0).uniform(-0.1, 0.1, (150, 4))
    env = gym.make("DaggerGym/HelicopterFunnel-v0", noise_scale=0.0, delay=delay).unwrapped
    env.reset(seed=0)
    full = _rollout(env, actions)
    start = 40
    restarted = gym.make("DaggerGym/HelicopterFunnel-v0", noise_scale=0.0, delay=delay).unwrapped
    obs, _ = restarted.reset(seed=1, options={"t": start, "state": full[start - 1][0]})
    np.testing.assert_allclose(obs, full[start - 1][0], atol=1e-12)
    tail = _rollout(restarted, actions[start:])
    assert len(tail) == env.horizon - start and tail[-1][3]  # truncated at the horizon
    for a, b in zip(full[start:], tail, strict=True):
        np.testing.assert_allclose(b[0], a[0], atol=1e-11)
        assert b[4] == pytest.approx(a[4], rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("task", ["hover", "funnel"])
@pytest.mark.parametrize("delay", [0, 1])
def test_reset_at_the_target_of_step_t_holds_the_target_without_noise(task, delay):
    env = gym.make(IDS[task == "funnel"], noise_scale=0.0, delay=delay).unwrapped
    start = 60
    obs, _ = env.reset(seed=0, options={"t": start})
    np.testing.assert_allclose(obs, env.target(start)[0], atol=1e-12)
    total = 0.0
    for t in range(start, env.horizon):
        obs, _, terminated, truncated, info = env.step(env.expert_action())
        # The expert's offsets k = u_ref + K x_ref hold the target up to rounding.
        np.testing.assert_allclose(obs, env.target(t + 1)[0], atol=1e-6)
        total += info["cost"]
        assert not terminated
    assert truncated and info["task_metrics"]["cost"] == pytest.approx(total) and total < 1e-9


def test_noisy_reset_at_t_of_a_batch_of_one_agrees_with_the_env():
    env = gym.make("DaggerGym/HelicopterHover-v0", delay=1).unwrapped
    x_ref, _ = env.target(30)
    state = x_ref + np.random.default_rng(3).normal(0, 0.05, x_ref.shape)
    obs, _ = env.reset(seed=5, options={"t": 30, "state": state})
    batch = HelicopterBatch(1, "hover", delay=1, seed=5)
    np.testing.assert_allclose(batch.reset(t=30, states=state[None])[0], obs, atol=1e-14)
    for _ in range(env.horizon - 30):
        action = env.expert_action()  # float32: the same action for both
        obs, _, _, truncated, info = env.step(action)
        batch_obs, cost, _, batch_info = batch.step(action[None])
        np.testing.assert_allclose(batch_obs[0], obs, atol=1e-12)
        assert cost[0] == pytest.approx(info["cost"], rel=1e-10)
    assert truncated and batch_info["truncated"]


def test_batch_starts_each_copy_from_its_own_state_or_one_shared_state():
    batch = HelicopterBatch(3, "funnel", noise_scale=0.0, seed=0)
    x_ref, _ = batch.target(10)
    states = x_ref + np.random.default_rng(1).normal(0, 0.2, (3, 12))
    obs = batch.reset(t=10, states=states)
    np.testing.assert_allclose(obs, states, atol=1e-12)
    assert batch.t == 10
    for _ in range(5):
        obs, *_ = batch.step(batch.expert_actions())
    for i in range(3):
        env = gym.make(IDS[1], noise_scale=0.0).unwrapped
        env.reset(options={"t": 10, "state": states[i]})
        for _ in range(5):
            single, *_ = env.step(env.expert_action())
        np.testing.assert_allclose(obs[i], single, atol=1e-10)
    np.testing.assert_allclose(batch.reset(t=10, states=states[0]), np.tile(states[0], (3, 1)))
    np.testing.assert_allclose(batch.reset(t=7), np.tile(batch.target(7)[0], (3, 1)), atol=1e-12)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"time": 3}, r"Unknown reset option 'time'\. The helicopter takes 't'"),
        ({"stat": np.zeros(16)}, "Did you mean 'state'"),
        ({"t": -1}, r"0 <= t < 100"),
        ({"t": 100}, r"0 <= t < 100"),
        ({"t": 2.5}, "must be an integer"),
        ({"t": True}, "must be an integer"),
        ({"t": 3, "state": np.zeros(12)}, r"shape \(16,\).*got shape \(12,\)"),
        ({"state": np.full(16, np.nan)}, "finite"),
        ({"state": "abc"}, "must be numbers"),
    ],
)
def test_bad_reset_options_raise_with_the_fix(options, match):
    env = gym.make("DaggerGym/HelicopterHover-v0", delay=1).unwrapped
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


def test_bad_batch_starts_raise_with_the_fix():
    batch = HelicopterBatch(2, "funnel", seed=0)
    with pytest.raises(ValueError, match=r"0 <= t < 150"):
        batch.reset(t=150)
    with pytest.raises(ValueError, match=r"\(12,\) or \(2, 12\)"):
        batch.reset(t=3, states=np.zeros((3, 12)))
    with pytest.raises(ValueError, match="finite"):
        batch.reset(states=np.full((2, 12), np.inf))


# --- Hiding the pending controls, cost matrices --------------------------------------------------


@pytest.mark.parametrize("task", ["hover", "funnel"])
def test_hidden_pending_controls_leave_the_body_state_and_the_expert_unchanged(task):
    shown = gym.make(IDS[task == "funnel"], delay=2).unwrapped
    hidden = gym.make(IDS[task == "funnel"], delay=2, observe_pending=False).unwrapped
    assert hidden.observation_space.shape == (12,) and shown.observation_space.shape == (20,)
    gymnasium_check_env(hidden, skip_render_check=True)
    obs, hidden_obs = shown.reset(seed=2)[0], hidden.reset(seed=2)[0]
    for _ in range(20):
        np.testing.assert_array_equal(hidden_obs, obs[:12])
        np.testing.assert_array_equal(hidden.expert_action(), shown.expert_action())
        obs = shown.step(shown.expert_action())[0]
        hidden_obs = hidden.step(hidden.expert_action())[0]
        assert hidden.observation_space.contains(hidden_obs)
    np.testing.assert_array_equal(hidden.target(5)[0], shown.target(5)[0][:12])
    batch = HelicopterBatch(2, task, delay=2, seed=0, observe_pending=False)
    assert batch.reset().shape == (2, 12) and batch.step(batch.expert_actions())[0].shape == (2, 12)
    assert batch.target(3)[0].shape == (12,) and batch.linearize(3)[0].shape == (12, 12)


@pytest.mark.parametrize("task", ["hover", "funnel"])
def test_hidden_pending_linearization_is_exact_along_the_target(task):
    env = gym.make(IDS[task == "funnel"], delay=1, observe_pending=False).unwrapped
    for t in (0, 17, env.horizon - 1):
        A, B, c = env.linearize(t)
        assert A.shape == (12, 12) and B.shape == (12, 4) and c.shape == (12,)
        x_ref, u_ref = env.target(t)
        np.testing.assert_allclose(A @ x_ref + B @ u_ref + c, env.target(t + 1)[0], atol=1e-9)
    if task == "hover":  # the undelayed approximation of hover is the helicopter without delay
        undelayed = gym.make(IDS[0]).unwrapped.linearize(0)
        for ours, theirs in zip(env.linearize(0), undelayed, strict=True):
            np.testing.assert_allclose(ours, theirs, atol=1e-8)


@pytest.mark.parametrize("observe_pending", [True, False])
def test_cost_matrices_give_the_step_cost(observe_pending):
    env = gym.make(IDS[1], delay=1, observe_pending=observe_pending).unwrapped
    Q, R = env.cost_matrices()
    size = env.observation_space.shape[0]
    assert Q.shape == (size, size) and R.shape == (4, 4)
    env.reset(seed=0)
    for t in range(5):
        action = env.expert_action() + 0.05
        obs, _, _, _, info = env.step(action)
        error, control = obs - env.target(t + 1)[0], action - env.target(t)[1]
        expected = error @ Q @ error + control @ R @ control
        assert info["cost"] == pytest.approx(expected, rel=1e-6)


def test_observe_pending_must_be_a_bool():
    from dagger_gym.envs.helicopter import HelicopterEnv

    with pytest.raises(ValueError, match="observe_pending must be True or False"):
        HelicopterEnv(observe_pending="no")
    with pytest.raises(ValueError, match="observe_pending must be True or False"):
        HelicopterBatch(2, observe_pending=None)


# --- Rendering ----------------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_array_frame_shows_the_helicopter_in_both_panels(env_id):
    from dagger_gym.envs.helicopter.render import BODY, FRAME_SHAPE, PANEL, PANEL_TOP, TRAIL

    env = gym.make(env_id, render_mode="rgb_array")
    assert env.metadata["render_modes"] == ["rgb_array"] and env.metadata["render_fps"] == 10
    env.reset(seed=0)
    first = env.render()
    for _ in range(30):
        env.step(env.unwrapped.expert_action())
    frame = env.render()
    assert frame.shape == FRAME_SHAPE == (308, 480, 3) and frame.dtype == np.uint8
    panels = frame[PANEL_TOP : PANEL_TOP + PANEL]  # without the titles and the legend
    for panel in (panels[:, :PANEL], panels[:, PANEL:]):
        assert np.all(panel == BODY, axis=-1).sum() > 20
        assert len(np.unique(panel.reshape(-1, 3), axis=0)) > 4
    if "Funnel" in env_id:  # the helicopter moved: its trail is drawn, the frame changed
        assert np.all(panels == TRAIL, axis=-1).sum() > 20
        assert np.abs(frame.astype(int) - first).sum() > 0


def test_rendering_passes_the_checker_and_sb3_make_vec_env_builds_the_env():
    from stable_baselines3.common.env_util import make_vec_env

    gymnasium_check_env(gym.make(IDS[1], render_mode="rgb_array").unwrapped)
    envs = make_vec_env(IDS[0], n_envs=2, seed=0)  # passes render_mode="rgb_array" itself
    assert envs.reset().shape == (2, 12)
    envs.close()
    assert gym.make(IDS[0]).unwrapped.render() is None
    from dagger_gym.envs.helicopter import HelicopterEnv

    with pytest.raises(ValueError, match="rgb_array"):
        HelicopterEnv(render_mode="ansi")
    with pytest.raises(RuntimeError, match="reset"):
        gym.make(IDS[0], render_mode="rgb_array").unwrapped.render()


def test_position_attitude_sensors_see_no_velocities_and_the_expert_still_flies():
    plain = HelicopterEnv(task="hover")
    env = HelicopterEnv(task="hover", observation="position_attitude", sensor_noise=0.05)
    gymnasium_check_env(env, skip_render_check=True)
    sb3_check_env(env)
    assert env.observation_space.shape == (6,)
    full, _ = plain.reset(seed=3)
    sensed, _ = env.reset(seed=3)
    assert np.allclose(env.target(0)[0], plain.target(0)[0][[3, 4, 5, 9, 10, 11]])
    assert env.cost_matrices()[0].shape == (6, 6)
    errors, costs = [], 0.0
    for _ in range(100):
        truth = env.unwrapped._obs[[3, 4, 5, 9, 10, 11]]
        errors.append(sensed - truth)
        sensed, _, terminated, truncated, info = env.step(env.expert_action())
        costs += info["cost"]
        assert not terminated
    assert 0.03 < np.std(errors) < 0.07  # N(0, 0.05^2) on every entry
    assert costs < 200  # the privileged expert hovers as it does with full observations
    with pytest.raises(ValueError, match="no model of the observation alone is linear"):
        env.linearize(0)
    with pytest.raises(ValueError, match="observation must be one of"):
        HelicopterEnv(observation="position")
    with pytest.raises(ValueError, match="sensor_noise must be a finite number"):
        HelicopterEnv(sensor_noise=-1.0)


def test_hidden_pending_controls_and_position_sensors_combine():
    env = HelicopterEnv(
        task="hover", delay=1, observe_pending=False, observation="position_attitude"
    )
    obs, _ = env.reset(seed=0)
    assert obs.shape == (6,)
    env = HelicopterEnv(task="hover", delay=1, observation="position_attitude")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (10,) and np.allclose(obs[6:], env.target(0)[1])
