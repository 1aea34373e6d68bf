from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from dagger_gym.data import AggregatedDataset, DatasetError


def _fill(dataset: AggregatedDataset, n: int, round_number: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    space = dataset.observation_space
    if isinstance(space, gym.spaces.Dict):
        obs = {k: np.stack([s.sample() for _ in range(n)]) for k, s in space.spaces.items()}
    else:
        obs = np.stack([space.sample() for _ in range(n)])
    actions = np.stack([dataset.action_space.sample() for _ in range(n)])
    costs = rng.random((n, dataset.n_costs)) if dataset.n_costs else None
    dataset.extend(
        obs,
        actions,
        round_number=round_number,
        episodes=np.arange(n) // 7,
        steps=np.arange(n) % 7,
        weights=rng.random(n),
        costs=costs,
    )


def test_keeps_dtypes_and_dict_keys():
    obs_space = gym.spaces.Dict(
        {
            "image": gym.spaces.Box(0, 255, (8, 8, 3), dtype=np.uint8),
            "state": gym.spaces.Box(-1, 1, (3,), dtype=np.float32),
        }
    )
    dataset = AggregatedDataset(obs_space, gym.spaces.Discrete(4))
    _fill(dataset, 50, 1)
    assert dataset.observations["image"].dtype == np.uint8
    assert dataset.observations["state"].dtype == np.float32
    assert dataset.actions.dtype == np.int64
    assert len(dataset) == 50


def test_appends_grow_capacity_geometrically():
    dataset = AggregatedDataset(gym.spaces.Box(-1, 1, (2,)), gym.spaces.Discrete(2))
    reallocations = 0
    last = dataset._actions.data
    for i in range(5000):
        dataset.extend(np.zeros((1, 2)), np.zeros(1), round_number=1, episodes=[0], steps=[i])
        if dataset._actions.data is not last:
            reallocations += 1
            last = dataset._actions.data
    assert len(dataset) == 5000
    assert reallocations <= 4  # 1024 -> 2048 -> 4096 -> 8192: doubling, amortised O(1)


@pytest.mark.parametrize(
    "obs_space, action_space, n_costs",
    [
        (gym.spaces.Box(0, 255, (6, 6, 1), dtype=np.uint8), gym.spaces.Discrete(3), 3),
        (gym.spaces.Box(-2, 2, (4,), dtype=np.float32), gym.spaces.Box(-1, 1, (2,)), None),
        (
            gym.spaces.Dict({"a": gym.spaces.Discrete(5), "b": gym.spaces.MultiBinary(3)}),
            gym.spaces.MultiDiscrete([2, 3]),
            None,
        ),
    ],
)
def test_round_trip_is_identical(tmp_path, obs_space, action_space, n_costs):
    dataset = AggregatedDataset(obs_space, action_space, n_costs=n_costs)
    _fill(dataset, 30, 1)
    _fill(dataset, 20, 2, seed=1)
    path = dataset.save(tmp_path / "data")
    assert path.suffix == ".npz" and not list(tmp_path.glob(".*tmp"))
    loaded = AggregatedDataset.load(path, obs_space, action_space)
    assert len(loaded) == len(dataset)
    if isinstance(obs_space, gym.spaces.Dict):
        for key in obs_space.spaces:
            np.testing.assert_array_equal(loaded.observations[key], dataset.observations[key])
            assert loaded.observations[key].dtype == dataset.observations[key].dtype
    else:
        np.testing.assert_array_equal(loaded.observations, dataset.observations)
        assert loaded.observations.dtype == dataset.observations.dtype
    for name in ("actions", "rounds", "episodes", "steps", "weights"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(dataset, name))
    if n_costs:
        np.testing.assert_array_equal(loaded.costs, dataset.costs)
    # The file is plain arrays: numpy reads it without pickle.
    with np.load(path, allow_pickle=False) as archive:
        assert "actions" in archive.files


def test_bad_batch_changes_nothing():
    dataset = AggregatedDataset(gym.spaces.Box(-1, 1, (3,)), gym.spaces.Discrete(2))
    _fill(dataset, 10, 1)
    with pytest.raises(DatasetError, match="observations has shape"):
        dataset.extend(
            np.zeros((4, 2)), np.zeros(4), round_number=2, episodes=np.zeros(4), steps=np.zeros(4)
        )
    assert len(dataset) == 10 and dataset.n_rounds == 1
    with pytest.raises(DatasetError, match="without costs"):
        dataset.extend(
            np.zeros((1, 3)),
            np.zeros(1),
            round_number=2,
            episodes=[0],
            steps=[0],
            costs=np.zeros((1, 2)),
        )
    assert len(dataset) == 10


def test_load_refuses_a_dataset_of_another_task(tmp_path):
    dataset = AggregatedDataset(gym.spaces.Box(-1, 1, (3,)), gym.spaces.Discrete(2))
    _fill(dataset, 5, 1)
    path = dataset.save(tmp_path / "d.npz")
    with pytest.raises(DatasetError, match="does not fit"):
        AggregatedDataset.load(path, gym.spaces.Box(-1, 1, (4,)), gym.spaces.Discrete(2))


def test_truncate_to_round_and_round_indices():
    dataset = AggregatedDataset(gym.spaces.Box(-1, 1, (3,)), gym.spaces.Discrete(2))
    for r in (1, 2, 3):
        _fill(dataset, 10 * r, r)
    np.testing.assert_array_equal(dataset.round_indices(2), np.arange(10, 30))
    dataset.truncate_to_round(2)
    assert len(dataset) == 30 and dataset.n_rounds == 2


_WRITER = """
import sys
import gymnasium as gym
import numpy as np
from dagger_gym.data import AggregatedDataset


def variant(writer, iteration):
    # Each (writer, iteration) writes a dataset of its own length and values.
    n = 50 + 7 * writer + iteration % 5
    dataset = AggregatedDataset(gym.spaces.Box(-1e6, 1e6, (64,)), gym.spaces.Discrete(1000))
    dataset.extend(
        np.full((n, 64), 1000 * writer + iteration, dtype=np.float32),
        np.full(n, iteration % 1000),
        round_number=1 + writer,
        episodes=np.arange(n),
        steps=np.zeros(n),
    )
    return dataset


if __name__ == "__main__":
    path, writer, iterations = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    for iteration in range(iterations):
        variant(writer, iteration).save(path)
"""


def test_concurrent_writers_never_corrupt_the_file(tmp_path):
    import importlib.util
    import subprocess
    import sys

    script = tmp_path / "writer.py"
    script.write_text(_WRITER)
    spec = importlib.util.spec_from_file_location("writer", script)
    writer_module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(writer_module)
    path = tmp_path / "shared.npz"
    iterations = 40
    writers = [
        subprocess.Popen([sys.executable, str(script), str(path), str(w), str(iterations)])
        for w in (0, 1)
    ]
    reads = 0
    # Read while both write: every read must see one whole dataset (the rename is atomic).
    while any(w.poll() is None for w in writers):
        if path.exists():
            loaded = AggregatedDataset.load(path)
            value = int(loaded.observations[0, 0])
            writer, iteration = divmod(value, 1000)
            assert np.all(loaded.observations == value) and writer in (0, 1)
            assert len(loaded) == len(writer_module.variant(writer, iteration))
            reads += 1
    assert [w.wait() for w in writers] == [0, 0]
    loaded = AggregatedDataset.load(path)
    writer, iteration = divmod(int(loaded.observations[0, 0]), 1000)
    expected = writer_module.variant(writer, iteration)
    assert iteration == iterations - 1  # the last write of one of the writers won
    for name in ("observations", "actions", "rounds", "episodes", "steps", "weights"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(expected, name))
    assert not list(tmp_path.glob(".shared.npz.*")), "temporary files were left behind"
