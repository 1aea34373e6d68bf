"""Minari export and import of the aggregated dataset (optional dependency ``minari``)."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

from dagger_gym.data import AggregatedDataset, DatasetError

# Minari warns about every metadata field left out (author, code_permalink, ...).
pytestmark = pytest.mark.filterwarnings("ignore::UserWarning:minari.*")

IMAGE_SPACE = gym.spaces.Dict(
    {
        "image": gym.spaces.Box(0, 255, (32, 32, 3), dtype=np.uint8),  # Minari's "image" size
        "state": gym.spaces.Box(-1, 1, (2,), dtype=np.float32),
    }
)


@pytest.fixture
def minari(tmp_path, monkeypatch):
    import minari as module  # the test extra installs it: fail, don't skip, without it

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    return module


def _collect(obs_space, action_space, n_costs=None, n_envs=3, seed=0):
    """Two rounds of ``n_envs`` envs stepping in lock-step, as a trainer records them."""
    rng = np.random.default_rng(seed)
    obs_space.seed(seed)
    action_space.seed(seed)
    dataset = AggregatedDataset(obs_space, action_space, n_costs=n_costs)
    episode_ids, steps, next_episode = np.arange(n_envs), np.zeros(n_envs, dtype=int), n_envs
    for round_number, n_steps in ((1, 5), (2, 4)):
        for _ in range(n_steps):
            samples = [obs_space.sample() for _ in range(n_envs)]
            if isinstance(obs_space, gym.spaces.Dict):
                obs = {key: np.stack([s[key] for s in samples]) for key in obs_space.spaces}
            else:
                obs = np.stack(samples)
            dataset.extend(
                obs,
                np.stack([action_space.sample() for _ in range(n_envs)]),
                round_number=round_number,
                episodes=episode_ids,
                steps=steps,
                weights=rng.random(n_envs),
                costs=rng.random((n_envs, n_costs)) if n_costs else None,
            )
            steps = steps + 1
            done = rng.random(n_envs) < 0.3  # episode 0..2 of round 1 may run into round 2
            episode_ids = np.where(done, next_episode + np.cumsum(done) - 1, episode_ids)
            next_episode += int(done.sum())
            steps[done] = 0
    return dataset


def _assert_same(loaded, dataset):
    assert len(loaded) == len(dataset) and loaded.n_costs == dataset.n_costs
    if isinstance(dataset.observations, dict):
        for key, value in dataset.observations.items():
            np.testing.assert_array_equal(loaded.observations[key], value)
            assert loaded.observations[key].dtype == value.dtype
    else:
        np.testing.assert_array_equal(loaded.observations, dataset.observations)
    for name in ("actions", "rounds", "episodes", "steps", "weights"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(dataset, name), err_msg=name)
    if dataset.costs is not None:
        np.testing.assert_array_equal(loaded.costs, dataset.costs)


@pytest.mark.parametrize(
    "obs_space, action_space, n_costs",
    [
        (gym.spaces.Box(-1, 1, (4,), dtype=np.float32), gym.spaces.Discrete(3), 3),
        (IMAGE_SPACE, gym.spaces.MultiDiscrete([2, 3]), None),
        (gym.spaces.Discrete(5), gym.spaces.Box(-1, 1, (2,), dtype=np.float32), None),
    ],
)
def test_round_trip_keeps_every_column(minari, obs_space, action_space, n_costs):
    dataset = _collect(obs_space, action_space, n_costs)
    exported = dataset.to_minari("dagger/roundtrip-v0")
    _assert_same(AggregatedDataset.from_minari("dagger/roundtrip-v0"), dataset)
    _assert_same(AggregatedDataset.from_minari(exported, obs_space, action_space), dataset)


def test_one_episode_per_round_and_episode_in_step_order(minari):
    dataset = _collect(gym.spaces.Box(-1, 1, (4,), dtype=np.float32), gym.spaces.Discrete(3), 3)
    exported = dataset.to_minari("dagger/episodes-v0")
    # Some env episodes ran over the round boundary: each part is an episode of its own.
    assert set(dataset.episodes[dataset.rounds == 1]) & set(dataset.episodes[dataset.rounds == 2])
    pairs = {(int(r), int(e)) for r, e in zip(dataset.rounds, dataset.episodes, strict=True)}
    assert exported.total_episodes == len(pairs)
    assert exported.total_steps == len(dataset)
    seen = set()
    for episode in exported.iterate_episodes():
        infos, length = episode.infos, len(episode)
        key = (int(infos["round"][0]), int(infos["episode"][0]))
        assert key not in seen and set(infos["round"]) == {key[0]}
        seen.add(key)
        index = infos["index"][:length]
        mask = (dataset.rounds == key[0]) & (dataset.episodes == key[1])
        np.testing.assert_array_equal(np.sort(index), np.flatnonzero(mask))
        assert np.all(np.diff(infos["step"][:length]) > 0)
        # Actions are the expert's labels, aligned with their observations.
        np.testing.assert_array_equal(episode.actions, dataset.actions[index])
        np.testing.assert_array_equal(episode.observations[:length], dataset.observations[index])
        np.testing.assert_array_equal(infos["costs"][:length], dataset.costs[index])
        # T + 1 observations: the last is a copy of the one before, and says so.
        assert len(episode.observations) == length + 1
        np.testing.assert_array_equal(episode.observations[-1], episode.observations[-2])
        assert infos["observation_is_copy"].tolist() == [False] * length + [True]
        assert not episode.rewards.any() and not episode.terminations.any()
        assert episode.truncations.tolist() == [False] * (length - 1) + [True]
    assert seen == pairs
    record = exported.storage.metadata["dagger_gym"]
    assert record["n_costs"] == 3 and "costs" in record["infos"]


def test_images_are_exported_losslessly(minari):
    # Minari JPEG-encodes uint8 images unless told not to; the labels belong to exact frames.
    dataset = _collect(IMAGE_SPACE, gym.spaces.Discrete(2))
    exported = dataset.to_minari("dagger/images-v0")
    episode = next(iter(exported.iterate_episodes()))
    index = episode.infos["index"][: len(episode)]
    np.testing.assert_array_equal(
        episode.observations["image"][:-1], dataset.observations["image"][index]
    )


def test_env_id_is_recorded(minari):
    env = gym.make("CartPole-v1")
    dataset = _collect(env.observation_space, env.action_space)
    exported = dataset.to_minari("dagger/cartpole-v0", env_id="CartPole-v1")
    assert exported.recover_environment().spec.id == "CartPole-v1"


def test_another_task_is_refused_naming_both_spaces(minari):
    dataset = _collect(gym.spaces.Box(-1, 1, (4,), dtype=np.float32), gym.spaces.Discrete(3))
    dataset.to_minari("dagger/other-v0")
    with pytest.raises(DatasetError, match=r"'dagger/other-v0'.*Discrete\(3\).*Discrete\(2\)"):
        AggregatedDataset.from_minari("dagger/other-v0", action_space=gym.spaces.Discrete(2))


def test_foreign_minari_dataset_reads_as_demonstrations(minari):
    from minari.data_collector import EpisodeBuffer

    obs_space, action_space = gym.spaces.Box(-1, 1, (2,), dtype=np.float32), gym.spaces.Discrete(2)
    lengths = (3, 5)
    buffers = [
        EpisodeBuffer(
            id=number,
            observations=np.full((length + 1, 2), number, dtype=np.float32),
            actions=np.arange(length) % 2,
            rewards=np.ones(length),
            terminations=np.eye(length, dtype=bool)[-1],
            truncations=np.zeros(length, dtype=bool),
        )
        for number, length in enumerate(lengths)
    ]
    minari.create_dataset_from_buffers(
        "other/demos-v0", buffers, observation_space=obs_space, action_space=action_space
    )
    loaded = AggregatedDataset.from_minari("other/demos-v0")
    assert len(loaded) == sum(lengths)  # the final observations, without actions, are dropped
    np.testing.assert_array_equal(loaded.episodes, [0, 0, 0, 1, 1, 1, 1, 1])
    np.testing.assert_array_equal(loaded.steps, [0, 1, 2, 0, 1, 2, 3, 4])
    np.testing.assert_array_equal(loaded.actions, [0, 1, 0, 0, 1, 0, 1, 0])
    np.testing.assert_array_equal(loaded.observations[:, 0], loaded.episodes)
    assert set(loaded.rounds) == {1} and loaded.costs is None


def test_empty_dataset_is_not_exported(minari):
    dataset = AggregatedDataset(gym.spaces.Box(-1, 1, (2,)), gym.spaces.Discrete(2))
    with pytest.raises(DatasetError, match="empty"):
        dataset.to_minari("dagger/empty-v0")


def test_malformed_id_is_refused_before_minari_writes_anything(minari, tmp_path):
    dataset = _collect(gym.spaces.Box(-1, 1, (2,), dtype=np.float32), gym.spaces.Discrete(2))
    with pytest.raises(DatasetError, match="'x/bad id' is not a Minari dataset id"):
        dataset.to_minari("x/bad id")
    assert not list((tmp_path / "minari").glob("**/*"))


def test_missing_minari_names_the_install_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "minari", None)  # as if it were not installed
    dataset = _collect(gym.spaces.Box(-1, 1, (2,), dtype=np.float32), gym.spaces.Discrete(2))
    hint = r'pip install "dagger-gym\[minari\]"'
    with pytest.raises(ImportError, match=hint):
        dataset.to_minari("dagger/none-v0")
    with pytest.raises(ImportError, match=hint):
        AggregatedDataset.from_minari("dagger/none-v0")


def test_missing_h5py_names_the_install_command(minari, monkeypatch):
    monkeypatch.setitem(sys.modules, "h5py", None)
    dataset = _collect(gym.spaces.Box(-1, 1, (2,), dtype=np.float32), gym.spaces.Discrete(2))
    with pytest.raises(ImportError, match=r"h5py.*dagger-gym\[minari\]"):
        dataset.to_minari("dagger/noh5py-v0")


def test_importing_the_package_does_not_import_minari():
    code = (
        "import sys, dagger_gym.data, dagger_gym.data.minari_export; print('minari' in sys.modules)"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == "False"


def test_bc_fits_from_an_exported_minari_dataset(minari):
    from stable_baselines3.common.evaluation import evaluate_policy

    from dagger_gym.trainers import BC

    teacher = BC("MlpPolicy", "CartPole-v1", steps_per_round=500, n_eval_episodes=0, seed=0)
    teacher.learn(1000)
    teacher.dataset.to_minari("dagger_gym/cartpole/bc-v0")
    student = BC("MlpPolicy", "CartPole-v1", n_eval_episodes=0, seed=1)
    student.fit("dagger_gym/cartpole/bc-v0", n_updates=2)  # a local Minari id
    assert len(student.dataset) == 1000
    np.testing.assert_array_equal(student.dataset.actions, teacher.dataset.actions)
    mean, _ = evaluate_policy(student, gym.make("CartPole-v1"), n_eval_episodes=5)
    assert mean >= 400  # the expert's 1,000 labels teach CartPole
