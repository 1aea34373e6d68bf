"""Model compression by DAgger (reference §5.4): the funnel flown faster, the quadrotor's course."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from dagger_gym.envs.helicopter import HelicopterEnv
from dagger_gym.sysid import ControlTask, evaluate_controller
from dagger_gym.trainers import ALGOS, DAggerModelCompression


def test_model_compression_reaches_the_fast_funnel_from_a_held_trim(tmp_path: Any) -> None:
    kwargs = {"revolution_time": 10.0}
    trainer = DAggerModelCompression(
        env="DaggerGym/HelicopterFunnel-v0",
        env_kwargs=kwargs,
        model_kwargs={"smoothing": 5},
        transitions_per_round=1500,
        n_eval_episodes=3,
        seed=0,
        checkpoint_dir=tmp_path,
    )
    expert = trainer.evaluate_expert(3)["mean_cost"]
    trainer.learn(1500)
    history = trainer.round_history
    assert history[0]["policy_fraction"] == 0.0  # round 1: the held control, no expert
    assert history[0]["eval_mean_cost"] > 100 * expert  # the trim alone does not fly the funnel
    resumed = DAggerModelCompression.resume(tmp_path, env="DaggerGym/HelicopterFunnel-v0",
                                            env_kwargs=kwargs)  # fmt: skip
    assert resumed.control_noise == 0.1 and resumed.exploration.name == "u"
    resumed.learn(13_500)
    assert resumed.round_history[-1]["policy_fraction"] == 1.0
    assert resumed.best_cost < 1.3 * expert  # rounds of its own controllers found the funnel
    with pytest.raises(ValueError, match="policy_fraction must be in"):
        DAggerModelCompression(env="DaggerGym/HelicopterFunnel-v0", policy_fraction=2.0)


def test_the_command_line_names_it() -> None:
    assert ALGOS["dagger-compression"] is DAggerModelCompression


def test_the_funnel_flies_faster_and_refuses_a_speed_without_trim() -> None:
    slow = HelicopterEnv(task="funnel")
    fast = HelicopterEnv(task="funnel", revolution_time=10.0)
    speed = [np.abs(env.task.x_ref[:, :3]).max() for env in (slow, fast)]
    assert speed[1] > 1.4 * speed[0]
    with pytest.raises(ValueError, match="fly it slower"):
        HelicopterEnv(task="funnel", revolution_time=5.0)
    with pytest.raises(ValueError, match="a positive number"):
        HelicopterEnv(task="funnel", revolution_time=-1.0)


def test_the_quadrotor_course_is_a_control_task_the_simulator_flies_exactly() -> None:
    env = gym.make("DaggerGym/QuadrotorTracking-v0")
    task = env.unwrapped
    assert env.spec.max_episode_steps == task.horizon == 450
    x_ref, u_ref = task.target(0)
    assert x_ref.shape == (18,) and u_ref.shape == (4,)
    np.testing.assert_allclose(task.step_model(task.x_ref[:-1], task.u_ref), task.x_ref[1:],
                               atol=1e-9)  # fmt: skip
    control = ControlTask.from_env(env)  # what system identification reads
    assert control.horizon == 450 and control.state_cost.shape == (18, 18)
    expert = evaluate_controller(env, lambda e, o, t: e.unwrapped.expert_action(), 2, 0, 450)
    held = evaluate_controller(env, lambda e, o, t: e.unwrapped.target(0)[1], 2, 0, 450)
    assert expert["failures"] == 0 and held["mean_cost"] > 100 * expert["mean_cost"]
    with pytest.raises(ValueError, match="segment_time must be at least"):
        gym.make("DaggerGym/QuadrotorTracking-v0", segment_time=0.1)
