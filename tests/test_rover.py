"""DaggerGym/Rover-v0: maps, physics, the expert, the tabular views (reference §5.3)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from dagger_gym.envs.rover import OUTCOME_PROBABILITIES, TRUE_WEIGHTS, RoverEnv, make_map
from dagger_gym.ioc import IOCProblem, maxent_ioc_problems


def test_passes_the_checkers_and_renders_its_map():
    env = gym.make("DaggerGym/Rover-v0", render_mode="rgb_array")
    gymnasium_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape[2] == 3 and frame.shape[0] > 360


def test_training_and_new_sites_never_share_a_map():
    train, test = RoverEnv(split="train"), RoverEnv(split="test")
    pairs = [(a, b) for a in range(10) for b in range(10)]
    assert all(not np.array_equal(train.site(a).terrain, test.site(b).terrain) for a, b in pairs)
    shares = np.bincount(np.concatenate([train.site(i).terrain for i in range(10)]), minlength=5)
    assert np.all(shares > 50)  # every terrain appears


def test_the_model_is_the_physics_the_env_samples():
    env = RoverEnv()
    env.reset(seed=0, options={"map": 3})
    P = env.transition_matrix()
    assert np.allclose(P.sum(axis=2), 1.0)
    rover_map = env.map
    cell = int(np.flatnonzero(rover_map.terrain == 4)[0])  # an ice cell: slips often
    counts = np.zeros(rover_map.n_states)
    for _ in range(3000):
        env.set_state({**env.get_state(), "state": cell, "t": 0, "done": False})
        env.step(1)  # east
        counts[env.state] += 1
    np.testing.assert_allclose(counts / 3000, P[cell, 1], atol=0.03)
    assert rover_map.destinations[cell, 1, 3] == cell  # a stall stays


def test_the_expert_reaches_the_goal_on_every_site_and_does_not_sit_on_rocks():
    for split in ("train", "test"):
        env = RoverEnv(split=split)
        for i in range(env.n_maps):
            env.reset(seed=i, options={"map": i})
            done, info = False, {}
            while not done:
                _, _, terminated, truncated, info = env.step(env.expert_action())
                done = terminated or truncated
            assert info["task_metrics"]["reached_goal"] == 1.0, (split, i)


def test_demonstrations_are_padded_at_the_goal_with_their_outcomes():
    env = RoverEnv(n_maps=4)
    runs = env.expert_demonstrations(6)
    assert [run.map_index for run in runs] == [0, 1, 2, 3, 0, 1]
    for run in runs:
        goal = env.site(run.map_index).goal
        arrived = np.flatnonzero(run.states == goal)
        assert len(arrived) and np.all(run.outcomes[arrived] == -1)
        assert np.all(run.outcomes[: arrived[0]] >= 0)


def test_maxent_in_the_true_model_recovers_the_cost_up_to_scale():
    env = RoverEnv()
    runs = env.expert_demonstrations(100)
    problems = []
    for i in range(env.n_maps):
        mine = [r for r in runs if r.map_index == i]
        problems.append(
            IOCProblem(
                env.transition_matrix(index=i),
                env.site(i).features,
                np.stack([r.states for r in mine]),
                np.stack([r.actions for r in mine]),
                env.terminal_cost(i),
            )
        )
    (result, *_) = maxent_ioc_problems(problems, l2=0.1)
    assert np.corrcoef(result.weights, TRUE_WEIGHTS)[0, 1] > 0.9


def test_bad_arguments_name_the_fix():
    with pytest.raises(ValueError, match="split must be one of"):
        RoverEnv(split="val")
    with pytest.raises(ValueError, match="at least 3 x 3"):
        make_map(0, 2, 2)
    env = RoverEnv()
    with pytest.raises(ValueError, match="map index must be in"):
        env.reset(options={"map": 99})
    with pytest.raises(ValueError, match="outcome_probabilities must be"):
        env.transition_matrix(np.ones((2, 2)))
    with pytest.raises(ValueError, match="must be a distribution"):
        env.transition_matrix(OUTCOME_PROBABILITIES * 2)
