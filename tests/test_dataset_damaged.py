"""Damaged, foreign and mismatched dataset files: each refused with the file and the problem."""

from __future__ import annotations

import json
import re

import gymnasium as gym
import numpy as np
import pytest

from dagger_gym.data import AggregatedDataset, DatasetError, check_compatible

OBS_SPACE = gym.spaces.Box(-1, 1, (3,), dtype=np.float32)
ACTION_SPACE = gym.spaces.Discrete(2)


def _dataset(n_costs: int | None = None, action_space: gym.Space = ACTION_SPACE):
    dataset = AggregatedDataset(OBS_SPACE, action_space, n_costs=n_costs)
    n = 12
    rng = np.random.default_rng(0)
    dataset.extend(
        rng.uniform(-1, 1, (n, 3)).astype(np.float32),
        np.stack([action_space.sample() for _ in range(n)]),
        round_number=1,
        episodes=np.arange(n) // 4,
        steps=np.arange(n) % 4,
        costs=rng.random((n, n_costs)) if n_costs else None,
    )
    return dataset


@pytest.fixture
def saved(tmp_path):
    return _dataset().save(tmp_path / "good.npz")


def _rewrite(source, target, **changes):
    """Copy a dataset file's entries to ``target``, replacing or (None) dropping some."""
    with np.load(source, allow_pickle=False) as archive:
        entries = {name: archive[name] for name in archive.files}
    for name, value in changes.items():
        name = name.replace("__", "/")
        if value is None:
            del entries[name]
        else:
            entries[name] = value
    np.savez(target, **entries)
    return target


def _header(path) -> dict:
    with np.load(path, allow_pickle=False) as archive:
        return json.loads(str(archive["header"]))


def _refused(path, *problem: str, **load_kwargs) -> str:
    with pytest.raises(DatasetError) as caught:
        AggregatedDataset.load(path, **load_kwargs)
    message = str(caught.value)
    assert str(path) in message, message
    for words in problem:
        assert re.search(words, message), f"{words!r} not in: {message}"
    return message


def test_truncated_file(saved):
    data = saved.read_bytes()
    saved.write_bytes(data[: len(data) // 2])
    _refused(saved, "truncated or damaged", "save")


def test_truncated_inside_an_array(saved, tmp_path):
    # Damage in the middle (bytes flipped), the central directory intact: the CRC catches it.
    data = bytearray(saved.read_bytes())
    start = data.index(b"actions.npy") + 200
    data[start : start + 8] = b"\xff" * 8
    saved.write_bytes(bytes(data))
    _refused(saved, "truncated or damaged")


def test_empty_file(tmp_path):
    path = tmp_path / "empty.npz"
    path.write_bytes(b"")
    _refused(path, "empty", "0 bytes")


def test_text_file(tmp_path):
    path = tmp_path / "notes.npz"
    path.write_text("observations,actions\n0.1,1\n")
    _refused(path, "not an .npz archive", "text")


def test_plain_npy(tmp_path):
    path = tmp_path / "actions.npy"
    np.save(path, np.zeros(5))
    _refused(path, r"single \.npy array", "AggregatedDataset.save")


def test_npz_without_header(tmp_path):
    path = tmp_path / "plain.npz"
    np.savez(path, observations=np.zeros((3, 3)), actions=np.zeros(3))
    _refused(path, "no 'header' entry", "observations")


def test_pickled_objects_are_never_loaded(saved, tmp_path):
    target = tmp_path / "pickled.npz"
    _rewrite(saved, target, actions=np.array([{"a": 1}] * 12, dtype=object))
    _refused(target, "pickled Python objects")


def test_missing_arrays(saved, tmp_path):
    target = _rewrite(saved, tmp_path / "missing.npz", meta__step=None)
    _refused(target, "missing", "meta/step")


def test_missing_costs_named_in_the_header(tmp_path):
    path = _dataset(n_costs=2).save(tmp_path / "costs.npz")
    target = _rewrite(path, tmp_path / "nocosts.npz", costs=None)
    _refused(target, "missing", "costs")


def test_arrays_of_different_lengths(saved, tmp_path):
    with np.load(saved) as archive:
        actions = archive["actions"]
    target = _rewrite(saved, tmp_path / "lengths.npz", actions=actions[:-2])
    _refused(target, "different lengths", "actions: 10", "meta/step: 12")


def test_header_not_json(saved, tmp_path):
    target = _rewrite(saved, tmp_path / "header.npz", header=np.array("{format_version: 1"))
    _refused(target, "header is not JSON")


def test_unknown_format_version(saved, tmp_path):
    header = _header(saved) | {"format_version": 99}
    target = _rewrite(saved, tmp_path / "future.npz", header=np.array(json.dumps(header)))
    _refused(target, "unknown format_version 99", "reads version 1", "upgrade")


def test_header_space_that_is_not_a_space(saved, tmp_path):
    header = _header(saved) | {"action_space": {"type": "Discrete"}}
    target = _rewrite(saved, tmp_path / "space.npz", header=np.array(json.dumps(header)))
    _refused(target, "action_space", "not a space description")


def test_label_outside_a_discrete_space(saved, tmp_path):
    with np.load(saved) as archive:
        actions = archive["actions"].copy()
    actions[5] = 7
    target = _rewrite(saved, tmp_path / "labels.npz", actions=actions)
    _refused(target, "expert label 5", "is 7", r"outside the space Discrete\(2\)")


def test_label_outside_a_multibinary_space(tmp_path):
    path = _dataset(action_space=gym.spaces.MultiBinary(2)).save(tmp_path / "mb.npz")
    with np.load(path) as archive:
        actions = archive["actions"].copy()
    actions[0] = [0, 2]
    target = _rewrite(path, tmp_path / "mb_bad.npz", actions=actions)
    _refused(target, "expert label 0", "outside")


def test_box_labels_outside_the_bounds_are_kept(tmp_path):
    # Decision (documented in spaces.first_outside): experts overshoot Box bounds and envs
    # clip, so such labels are legal training targets; refusing them would lose data.
    dataset = _dataset(action_space=gym.spaces.Box(-1, 1, (2,), dtype=np.float32))
    dataset.actions[0] = [3.0, -5.0]
    loaded = AggregatedDataset.load(dataset.save(tmp_path / "box.npz"))
    np.testing.assert_array_equal(loaded.actions[0], [3.0, -5.0])


def test_nan_observation(saved, tmp_path):
    with np.load(saved) as archive:
        obs = archive["obs/"].copy()
    obs[4, 1] = np.nan
    target = _rewrite(saved, tmp_path / "nan.npz", obs__=obs)
    _refused(target, "observation 4", "NaN or inf")


def test_inf_label(tmp_path):
    path = _dataset(action_space=gym.spaces.Box(-1, 1, (2,), dtype=np.float32)).save(
        tmp_path / "box.npz"
    )
    with np.load(path) as archive:
        actions = archive["actions"].copy()
    actions[2, 0] = np.inf
    target = _rewrite(path, tmp_path / "inf.npz", actions=actions)
    _refused(target, "expert label 2", "NaN or inf")


def test_nan_cost(tmp_path):
    path = _dataset(n_costs=2).save(tmp_path / "costs.npz")
    with np.load(path) as archive:
        costs = archive["costs"].copy()
    costs[3, 1] = np.nan
    target = _rewrite(path, tmp_path / "nan_costs.npz", costs=costs)
    _refused(target, r"costs\[3\]", "NaN or inf")


def test_observation_shape_that_does_not_match_the_space(saved, tmp_path):
    target = _rewrite(saved, tmp_path / "shape.npz", obs__=np.zeros((12, 4), dtype=np.float32))
    _refused(target, "obs/ has shape", r"\(12, 4\)", r"\(12, 3\)", "observation space")


def test_observation_of_the_wrong_kind(saved, tmp_path):
    target = _rewrite(saved, tmp_path / "dtype.npz", obs__=np.zeros((12, 3), dtype=np.complex64))
    _refused(target, "complex64", "float32")


def test_decreasing_rounds(saved, tmp_path):
    rounds = np.array([1] * 6 + [2] * 3 + [1] * 3, dtype=np.int32)
    target = _rewrite(saved, tmp_path / "rounds.npz", meta__round=rounds)
    _refused(target, r"meta/round\[9\]", "below the round before it")


def test_a_folder(tmp_path):
    _refused(tmp_path, "is a folder")


def test_missing_file_names_both_candidates(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"nothing\.npz"):
        AggregatedDataset.load(tmp_path / "nothing")


# ------------------------------------------------------------------ another task, costs
def test_another_task_names_both_spaces(saved):
    message = _refused(
        saved,
        r"Box\(-1\.0, 1\.0, \(3,\), float32\)",
        r"Box\(-1\.0, 1\.0, \(4,\), float32\)",
        "does not fit",
        observation_space=gym.spaces.Box(-1, 1, (4,), dtype=np.float32),
    )
    assert "action space" not in message


def test_another_number_of_discrete_actions_is_another_task(saved):
    # Same layout (one int64 per label), different meaning: labels of 2 actions are not of 3.
    _refused(saved, r"Discrete\(2\)", r"Discrete\(3\)", action_space=gym.spaces.Discrete(3))


def test_cost_vectors_missing_where_a_trainer_needs_them(saved):
    _refused(saved, "holds no cost vectors", "2 costs per sample", "SEARN", n_costs=2)


def test_cost_vectors_where_a_trainer_uses_none(tmp_path):
    path = _dataset(n_costs=2).save(tmp_path / "costs.npz")
    _refused(path, "cost vector of 2 costs", "uses none", n_costs=None)
    assert AggregatedDataset.load(path).n_costs == 2  # the default accepts either


def test_check_compatible_on_a_dataset_in_memory():
    dataset = _dataset(n_costs=2)
    check_compatible(dataset, OBS_SPACE, ACTION_SPACE, n_costs=2)
    with pytest.raises(DatasetError, match=r"given to fit.*Discrete\(2\).*Discrete\(4\)"):
        check_compatible(
            dataset, OBS_SPACE, gym.spaces.Discrete(4), source="The dataset given to fit"
        )
    with pytest.raises(DatasetError, match="holds 2 costs per sample, but 4"):
        check_compatible(dataset, n_costs=4)
