"""DaggerGym/PointCloud-v0: inference over a scan as steps, and the scene graphs behind it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dagger_gym  # noqa: F401  (registers the ids)
from dagger_gym.envs.pointcloud.env import N_CLASSES, PointCloudEnv
from dagger_gym.envs.pointcloud.scenes import scene_graph
from dagger_gym.structured import InferenceMachine, input_size, make_classifier

SMALL = {"n_points": 300, "n_passes": 2, "n_scenes": 3}


def _play(env: PointCloudEnv, choose) -> tuple[list[dict], float]:
    _, info = env.reset(seed=0)
    infos, total, done = [info], 0.0, False
    while not done:
        _, reward, terminated, truncated, info = env.step(choose(env))
        infos.append(info)
        total += reward
        done = terminated or truncated
        assert not truncated
    return infos, total


def test_an_episode_labels_every_point_once_per_pass():
    env = PointCloudEnv(**SMALL)
    infos, _ = _play(env, lambda e: 0)
    steps = infos[:-1]  # the observation returned with each step's info, before acting
    assert len(steps) == 2 * 300
    for number in range(2):
        nodes = [i["node"] for i in steps if i["pass"] == number]
        assert sorted(nodes) == list(range(300))  # a permutation: each point once
    assert [i["pass"] for i in steps] == [0] * 300 + [1] * 300


def test_the_expert_labels_the_scene_perfectly_and_the_return_counts_the_last_pass():
    env = PointCloudEnv(**SMALL)
    infos, total = _play(env, lambda e: e.expert_action())
    metrics = infos[-1]["task_metrics"]
    assert metrics["accuracy"] == 1.0 and metrics["macro_f1"] == 1.0
    assert metrics["weight"] == 300 and total == 300.0
    assert all("task_metrics" not in i for i in infos[:-1])


def test_the_second_pass_sees_the_neighbours_labels_of_the_first():
    env = PointCloudEnv(**SMALL)
    obs, _ = env.reset(seed=1)
    assert np.allclose(obs[-N_CLASSES:], 1.0 / N_CLASSES)  # nothing labelled yet
    rng = np.random.default_rng(0)
    given = rng.integers(0, N_CLASSES, size=300)
    for _ in range(300):
        obs, *_, info = env.step(int(given[env._node()]))
    graph = env.unwrapped.graph
    node = info["node"]
    senders = graph.src[graph.dst == node]
    shares = np.bincount(given[senders], minlength=N_CLASSES) / len(senders)
    assert info["pass"] == 1 and np.allclose(obs[-N_CLASSES:], shares)


def test_the_splits_hold_different_scenes_and_reset_can_pick_one():
    train, test = scene_graph("train", 0, 300), scene_graph("test", 0, 300)
    assert not np.array_equal(train.points, test.points)
    env = PointCloudEnv(split="test", **SMALL)
    _, info = env.reset(options={"scene": 0})
    assert info["scene"] == 0 and np.array_equal(env.points, test.points)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"split": "training"}, "split must be one of"),
        ({"n_points": 10}, "n_points must be an integer >= 50"),
        ({"n_passes": 0}, "n_passes must be an integer >= 1"),
    ],
)
def test_arguments_that_cannot_work_are_named(kwargs, words):
    with pytest.raises(ValueError, match=words):
        PointCloudEnv(**{**SMALL, **kwargs})


def test_a_bad_action_or_a_step_after_the_end_is_refused():
    env = PointCloudEnv(**SMALL)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="class index 0..4"):
        env.step(5)
    _play(env, lambda e: 0)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(0)


def test_the_frame_shows_truth_and_labels_side_by_side():
    env = gym.make("DaggerGym/PointCloud-v0", render_mode="rgb_array", **SMALL)
    env.reset(seed=0)
    for _ in range(150):
        env.step(3)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[1] > 2 * frame.shape[0]
    left, right = np.array_split(frame[30:-30], 2, axis=1)
    assert (left != right).any()  # half the points still grey on the right


def test_the_batched_machine_runs_on_the_graph_the_env_steps_through():
    env = PointCloudEnv(**SMALL)
    env.reset(seed=0)
    graph = env.unwrapped.graph
    classifier = make_classifier("linear", input_size(graph.features.shape[1], N_CLASSES), 5)
    labels = InferenceMachine(classifier, N_CLASSES, messages="mean_field").predict(graph)
    assert labels.shape == (300,) and labels.min() >= 0 and labels.max() < N_CLASSES


def test_registering_the_task_does_not_import_scipy():
    """``import dagger_gym`` registers the id; the k-d tree (scipy, 27 MiB) waits for a scene."""
    import subprocess
    import sys

    code = "import sys, dagger_gym, dagger_gym.trainers; print('scipy' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"
