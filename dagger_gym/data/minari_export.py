"""Export the aggregated dataset to Minari, and import Minari datasets (optional: ``minari``).

`Minari <https://minari.farama.org>`_ (0.5.x) is the Farama standard for offline datasets; an
export lets other libraries train on what DAgger collected, and an import lets ``BC.fit`` train
on Minari demonstrations. ``minari`` is imported only when one of these functions runs.

Layout of an export (also recorded in the dataset's metadata under ``"dagger_gym"``):

- One Minari episode per (round, episode id) of the dataset, in order of first appearance, its
  samples sorted by step. An env episode that ran over a round boundary becomes two episodes.
  Trainers that label only some steps (SEARN, forward training) leave gaps: ``infos["step"]``
  holds each sample's true time step.
- ``actions``: the expert's labels (a_expert of the reference's D = {(s, pi*(s))}). The dataset
  does not record the executed (behaviour) action, nor whether the expert or the learner acted,
  so neither is exported.
- ``observations``: T + 1 per episode, as Minari requires; the dataset does not hold the
  observation after the last labelled step, so observation T is a copy of observation T - 1
  (``infos["observation_is_copy"]`` is True there and only there).
- ``infos`` (T + 1 entries, entry t describing observation t; entry T repeats entry T - 1):
  ``round``, ``episode`` (the dataset's episode id), ``step``, ``weight``, ``index`` (the sample's
  position in the dataset, so an import restores the order exactly), ``costs`` (only in a
  dataset with cost vectors) and ``observation_is_copy``.
- ``rewards``: 0 (the dataset records none); ``terminations``: False; ``truncations``: True at
  the last step only (how the episode really ended is not recorded).
"""

from __future__ import annotations

import importlib.util
import inspect
from types import ModuleType
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from dagger_gym.data.errors import DatasetError
from dagger_gym.data.spaces import observation_layout
from dagger_gym.data.validation import META_FIELDS, DatasetArrays, check_spaces, validate_arrays

if TYPE_CHECKING:
    import minari

    from dagger_gym.data.dataset import AggregatedDataset

__all__ = ["METADATA_KEY", "from_minari", "to_minari"]

METADATA_KEY = "dagger_gym"
_INSTALL = 'pip install "dagger-gym[minari]"'
_INFO_FIELDS = ("round", "episode", "step", "weight", "index")
_DESCRIPTION = (
    "Aggregated dataset of dagger-gym (DAgger, Ross 2011, Algorithm 4.1): actions are the "
    "expert's labels; the last observation of each episode is a copy of the one before "
    "(infos['observation_is_copy']); rewards are not recorded (0)."
)


def _import_minari(needs_h5py: bool) -> ModuleType:
    try:
        import minari
    except ImportError as exc:
        raise ImportError(f"Minari export and import need the minari package: {_INSTALL}") from exc
    if needs_h5py and importlib.util.find_spec("h5py") is None:
        raise ImportError(f"Minari's default (HDF5) storage needs h5py: {_INSTALL}")
    return minari


def to_minari(
    dataset: AggregatedDataset,
    dataset_id: str,
    *,
    env_id: str | None = None,
    **minari_kwargs: Any,
) -> minari.MinariDataset:
    """Write ``dataset`` as the Minari dataset ``dataset_id`` (no env steps are taken).

    Args:
        dataset: The aggregated dataset.
        dataset_id: The Minari id, ``(namespace/)name-v(version)``; it must not exist yet.
        env_id: The Gymnasium id of the task (Minari makes the env once to record its spec).
        **minari_kwargs: Passed to ``minari.create_dataset_from_buffers``. ``description``
            defaults to the layout above; ``jpeg_encoding`` to False (lossless images).

    Returns:
        The new ``minari.MinariDataset``, in ``MINARI_DATASETS_PATH`` (default ``~/.minari``).

    Raises:
        ImportError: Without ``minari`` (and ``h5py`` for the HDF5 storage).
        DatasetError: If the dataset is empty or the id malformed.
    """
    minari = _import_minari(needs_h5py=minari_kwargs.get("data_format") in (None, "hdf5"))
    from minari.data_collector import EpisodeBuffer

    if len(dataset) == 0:
        raise DatasetError("The dataset is empty: there is nothing to export to Minari.")
    _check_id(dataset_id)
    buffers = [
        EpisodeBuffer(id=number, **_episode(dataset, indices))
        for number, indices in enumerate(_episode_runs(dataset))
    ]
    minari_kwargs.setdefault("description", _DESCRIPTION)
    create = minari.create_dataset_from_buffers
    if "jpeg_encoding" in inspect.signature(create).parameters:
        # Minari JPEG-encodes uint8 images by default: lossy, so labels would no longer
        # belong to the observations they were given for.
        minari_kwargs.setdefault("jpeg_encoding", False)
    exported = create(
        dataset_id,
        buffers,
        env=env_id,
        observation_space=dataset.observation_space,
        action_space=dataset.action_space,
        **minari_kwargs,
    )
    exported.storage.update_metadata({METADATA_KEY: _layout_record(dataset)})
    return exported


def _check_id(dataset_id: str) -> None:
    # Minari makes the dataset's folder before it parses the id: a bad id would leave an empty
    # folder behind that blocks the id from then on.
    from minari.dataset.minari_dataset import parse_dataset_id

    try:
        parse_dataset_id(dataset_id)
    except ValueError as exc:
        raise DatasetError(
            f"{dataset_id!r} is not a Minari dataset id: use (namespace/)name-v(version), "
            "e.g. 'dagger-gym/cartpole-dagger-v0' (a namespace has two characters or more)."
        ) from exc


def _episode_runs(dataset: AggregatedDataset) -> list[np.ndarray]:
    """Sample indices of each (round, episode), episodes by first appearance, steps sorted."""
    pairs = np.stack([dataset.rounds.astype(np.int64), dataset.episodes], axis=1)
    _, first, inverse = np.unique(pairs, axis=0, return_index=True, return_inverse=True)
    rank = np.argsort(np.argsort(first))[inverse.reshape(-1)]
    order = np.lexsort((np.arange(len(dataset)), dataset.steps, rank))
    boundaries = np.flatnonzero(np.diff(rank[order])) + 1
    return np.split(order, boundaries)


def _episode(dataset: AggregatedDataset, indices: np.ndarray) -> dict[str, Any]:
    """The fields of one Minari episode (see the module docstring)."""
    padded = np.append(indices, indices[-1])  # T + 1 entries: the last one repeated
    length = len(indices)
    observations = dataset.observations
    if isinstance(observations, dict):
        episode_obs: Any = {key: value[padded] for key, value in observations.items()}
    else:
        episode_obs = observations[padded]
    infos: dict[str, np.ndarray] = {
        "round": dataset.rounds[padded],
        "episode": dataset.episodes[padded],
        "step": dataset.steps[padded],
        "weight": dataset.weights[padded],
        "index": padded.astype(np.int64),
        "observation_is_copy": np.arange(length + 1) == length,
    }
    if dataset.costs is not None:
        infos["costs"] = dataset.costs[padded]
    truncations = np.zeros(length, dtype=bool)
    truncations[-1] = True
    return {
        "observations": episode_obs,
        "actions": dataset.actions[indices],
        "rewards": np.zeros(length, dtype=np.float64),
        "terminations": np.zeros(length, dtype=bool),
        "truncations": truncations,
        "infos": infos,
    }


def _layout_record(dataset: AggregatedDataset) -> dict[str, Any]:
    return {
        "format_version": 1,
        "n_costs": dataset.n_costs,
        "actions": "expert labels",
        "final_observation": "copy of the observation before it (infos['observation_is_copy'])",
        "rewards": "not recorded (0)",
        "infos": [
            *_INFO_FIELDS,
            "observation_is_copy",
            *(["costs"] if dataset.costs is not None else []),
        ],
    }


def from_minari(
    source: minari.MinariDataset | str,
    observation_space: gym.Space[Any] | None = None,
    action_space: gym.Space[Any] | None = None,
) -> DatasetArrays:
    """Read a Minari dataset as checked dataset columns.

    A dataset written by :func:`to_minari` comes back as it was: observations, labels,
    rounds, episodes, steps, weights and costs, in the original order. Any other Minari
    dataset is read as demonstrations: its ``actions`` become the expert labels, observation t
    is paired with action t (the final observation, which has no action, is dropped), all in
    round 1, with the Minari episode id as the episode and 0, 1, ... as the steps.

    Args:
        source: A ``minari.MinariDataset``, or the id of a local one.
        observation_space: The space the data must fit (and is given); default: Minari's.
        action_space: Likewise for the labels.

    Returns:
        The columns (``AggregatedDataset.from_minari`` wraps them).

    Raises:
        ImportError: Without ``minari``.
        DatasetError: If the data does not fit the spaces, or its values are invalid.
    """
    minari = _import_minari(needs_h5py=False)
    dataset = minari.load_dataset(source) if isinstance(source, str) else source
    name = f"The Minari dataset {dataset.id!r}"
    try:
        observation_layout(dataset.observation_space)
        observation_layout(dataset.action_space)
    except DatasetError as exc:
        raise DatasetError(f"{name}: {exc}") from exc
    record = dataset.storage.metadata.get(METADATA_KEY)
    n_costs = record.get("n_costs") if isinstance(record, dict) else None
    stored = (dataset.observation_space, dataset.action_space, n_costs)
    check_spaces(*stored, observation_space, action_space, ..., name)
    columns = _read_episodes(dataset, from_dagger_gym=isinstance(record, dict), name=name)
    arrays = DatasetArrays(
        observation_space=observation_space or dataset.observation_space,
        action_space=action_space or dataset.action_space,
        n_costs=n_costs,
        observations={key: columns.pop(f"obs/{key}") for key in _obs_keys(dataset)},
        actions=columns.pop("actions"),
        meta={field: columns.pop(field) for field in META_FIELDS},
        costs=columns.pop("costs", None),
    )
    validate_arrays(arrays, name)
    return arrays


def _obs_keys(dataset: minari.MinariDataset) -> list[str]:
    return list(observation_layout(dataset.observation_space))


def _read_episodes(
    dataset: minari.MinariDataset, *, from_dagger_gym: bool, name: str
) -> dict[str, np.ndarray]:
    parts: dict[str, list[np.ndarray]] = {}
    keys = _obs_keys(dataset)
    for episode in dataset.iterate_episodes():
        length = len(episode.rewards)
        if length == 0:
            continue
        observations = episode.observations
        for key in keys:
            value = observations[key] if key else observations
            parts.setdefault(f"obs/{key}", []).append(np.asarray(value)[:length])
        parts.setdefault("actions", []).append(np.asarray(episode.actions)[:length])
        for field, value in _episode_meta(episode, length, from_dagger_gym).items():
            parts.setdefault(field, []).append(value)
    if not parts:
        raise DatasetError(f"{name} holds no steps: there is nothing to import.")
    columns = {field: np.concatenate(values) for field, values in parts.items()}
    index = columns.pop("index", None)
    if index is not None and len(index) == len(columns["actions"]):
        order = np.argsort(index, kind="stable")
        columns = {field: value[order] for field, value in columns.items()}
    return columns


def _episode_meta(episode: Any, length: int, from_dagger_gym: bool) -> dict[str, np.ndarray]:
    infos = episode.infos or {}
    if from_dagger_gym and all(field in infos for field in _INFO_FIELDS):
        meta = {field: np.asarray(infos[field])[:length] for field in _INFO_FIELDS}
        if "costs" in infos:
            meta["costs"] = np.asarray(infos["costs"])[:length]
        return meta
    return {
        "round": np.ones(length, dtype=np.int32),
        "episode": np.full(length, int(episode.id), dtype=np.int64),
        "step": np.arange(length, dtype=np.int32),
        "weight": np.ones(length, dtype=np.float32),
    }
