"""The aggregated dataset D of DAgger (reference Algorithm 4.1: D <- D U D_i).

Append-only, with amortised O(1) appends (capacity doubles), observations kept in their own
dtype (uint8 images stay uint8, so a million 84x84 frames cost 7 GB and not 28 GB), Dict
observations held key by key, and per-sample bookkeeping: the round, episode and step a sample
comes from, a weight, and optionally a cost vector (one cost per action, for the cost-sensitive
reductions: SEARN, AggreVaTe). Saved with ``numpy.savez`` and read with
``numpy.load(allow_pickle=False)``: a dataset file never runs code (:mod:`dagger_gym.data.io`);
every file is checked on load (:mod:`dagger_gym.data.validation`); Minari export and import
live in :mod:`dagger_gym.data.minari_export`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from types import EllipsisType
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from dagger_gym.data.errors import DatasetError
from dagger_gym.data.io import read_dataset_file, write_dataset_file
from dagger_gym.data.spaces import leaf_layout, observation_layout
from dagger_gym.data.validation import DatasetArrays

if TYPE_CHECKING:
    import minari

__all__ = ["AggregatedDataset", "DatasetError"]


class _Column:
    """One growable array: amortised O(1) appends by doubling the capacity."""

    def __init__(self, shape: tuple[int, ...], dtype: np.dtype[Any], capacity: int = 1024) -> None:
        self.shape = shape
        self.dtype = np.dtype(dtype)
        self.data = np.empty((capacity, *shape), dtype=self.dtype)
        self.size = 0

    def extend(self, values: np.ndarray) -> None:
        n = len(values)
        needed = self.size + n
        if needed > len(self.data):
            capacity = max(needed, 2 * len(self.data))
            grown = np.empty((capacity, *self.shape), dtype=self.dtype)
            grown[: self.size] = self.data[: self.size]
            self.data = grown
        self.data[self.size : needed] = values
        self.size = needed

    @classmethod
    def holding(cls, values: np.ndarray, dtype: np.dtype[Any]) -> _Column:
        """A column that takes ``values`` over without a copy (loading doubles no memory)."""
        column = cls(values.shape[1:], dtype, capacity=0)
        data = np.ascontiguousarray(values, dtype=column.dtype)
        # truncate() then extend() writes in place: a read-only buffer must be copied first.
        column.data = data if data.flags.writeable else data.copy()
        column.size = len(values)
        return column

    def view(self) -> np.ndarray:
        return self.data[: self.size]

    def truncate(self, size: int) -> None:
        self.size = min(self.size, size)


class AggregatedDataset:
    """The aggregated dataset: every (observation, expert label) pair collected so far.

    Args:
        observation_space: The env's observation space (Box, Discrete, MultiDiscrete,
            MultiBinary or a flat Dict of these).
        action_space: The env's action space; labels are stored in its dtype and shape.
        n_costs: Length of the optional per-sample cost vector (the number of discrete actions
            for cost-sensitive learners); ``None`` stores no costs.
    """

    def __init__(
        self,
        observation_space: gym.Space[Any],
        action_space: gym.Space[Any],
        n_costs: int | None = None,
    ) -> None:
        self.observation_space = observation_space
        self.action_space = action_space
        self.n_costs = n_costs
        self._is_dict = isinstance(observation_space, gym.spaces.Dict)
        self._obs = {
            key: _Column(shape, dtype)
            for key, (shape, dtype) in observation_layout(observation_space).items()
        }
        action_shape, action_dtype = leaf_layout(action_space)
        self._actions = _Column(action_shape, action_dtype)
        self._meta = {
            "round": _Column((), np.dtype(np.int32)),
            "episode": _Column((), np.dtype(np.int64)),
            "step": _Column((), np.dtype(np.int32)),
            "weight": _Column((), np.dtype(np.float32)),
        }
        self._costs = _Column((n_costs,), np.dtype(np.float32)) if n_costs is not None else None

    # ------------------------------------------------------------------ size and access
    def __len__(self) -> int:
        return self._actions.size

    @property
    def observations(self) -> np.ndarray | dict[str, np.ndarray]:
        """All observations (a view; a dict of views for Dict spaces)."""
        if self._is_dict:
            return {key: column.view() for key, column in self._obs.items()}
        return self._obs[""].view()

    @property
    def actions(self) -> np.ndarray:
        """All expert labels (a view)."""
        return self._actions.view()

    @property
    def rounds(self) -> np.ndarray:
        """The round (1-based) each sample was collected in."""
        return self._meta["round"].view()

    @property
    def episodes(self) -> np.ndarray:
        """The episode index of each sample (unique over the whole run)."""
        return self._meta["episode"].view()

    @property
    def steps(self) -> np.ndarray:
        """The time step within its episode of each sample (0-based)."""
        return self._meta["step"].view()

    @property
    def weights(self) -> np.ndarray:
        """The weight of each sample in the learner's loss."""
        return self._meta["weight"].view()

    @property
    def costs(self) -> np.ndarray | None:
        """The per-sample cost vectors, or None when the dataset holds none."""
        return self._costs.view() if self._costs is not None else None

    @property
    def n_rounds(self) -> int:
        """The last round that has samples (0 when empty)."""
        return int(self.rounds.max()) if len(self) else 0

    def round_indices(self, round_number: int) -> np.ndarray:
        """Indices of the samples collected in ``round_number``."""
        return np.flatnonzero(self.rounds == round_number)

    def get(self, indices: np.ndarray | slice) -> dict[str, Any]:
        """A batch: ``obs`` (array or dict), ``actions``, ``weights``, ``costs``, ``steps``.

        Args:
            indices: Sample indices (an integer array or a slice).

        Returns:
            A dict of numpy arrays (copies for fancy indices, views for slices).
        """
        if self._is_dict:
            obs: Any = {key: column.view()[indices] for key, column in self._obs.items()}
        else:
            obs = self._obs[""].view()[indices]
        batch = {
            "obs": obs,
            "actions": self.actions[indices],
            "weights": self.weights[indices],
            "steps": self.steps[indices],
        }
        if self._costs is not None:
            batch["costs"] = self._costs.view()[indices]
        return batch

    # ------------------------------------------------------------------ appending
    def extend(
        self,
        observations: np.ndarray | Mapping[str, np.ndarray],
        actions: np.ndarray,
        *,
        round_number: int,
        episodes: np.ndarray,
        steps: np.ndarray,
        weights: np.ndarray | None = None,
        costs: np.ndarray | None = None,
    ) -> None:
        """Append a batch of samples (all arrays share the leading axis).

        The batch is checked before anything is written, so a bad batch leaves the dataset as
        it was.

        Args:
            observations: Observations, in the observation space's layout.
            actions: Expert labels, in the action space's layout.
            round_number: The round they were collected in.
            episodes: The episode index of each sample.
            steps: The step within its episode of each sample.
            weights: Sample weights (default 1).
            costs: Cost vectors (required when the dataset was made with ``n_costs``).

        Raises:
            DatasetError: If shapes disagree with the spaces or with each other.
        """
        actions = np.asarray(actions)
        n = len(actions)
        obs_arrays = self._check_observations(observations, n)
        action_shape = self._actions.shape
        if actions.shape[1:] != action_shape:
            actions = actions.reshape((n, *action_shape))
        columns: list[tuple[_Column, np.ndarray]] = [
            (self._obs[key], value) for key, value in obs_arrays.items()
        ]
        columns.append((self._actions, actions))
        meta_values: dict[str, np.ndarray] = {
            "round": np.full(n, round_number, dtype=np.int32),
            "episode": np.asarray(episodes, dtype=np.int64).reshape(n),
            "step": np.asarray(steps, dtype=np.int32).reshape(n),
            "weight": (
                np.ones(n, dtype=np.float32)
                if weights is None
                else np.asarray(weights, dtype=np.float32).reshape(n)
            ),
        }
        columns.extend((self._meta[name], value) for name, value in meta_values.items())
        if self._costs is not None:
            if costs is None:
                raise DatasetError("This dataset stores a cost vector per sample: pass costs=.")
            costs = np.asarray(costs, dtype=np.float32)
            if costs.shape != (n, self.n_costs):
                raise DatasetError(
                    f"costs has shape {costs.shape}; expected ({n}, {self.n_costs}): one cost per "
                    "action for each sample."
                )
            columns.append((self._costs, costs))
        elif costs is not None:
            raise DatasetError("This dataset was made without costs: create it with n_costs=N.")
        for column, values in columns:
            column.extend(values)

    def _check_observations(
        self, observations: np.ndarray | Mapping[str, np.ndarray], n: int
    ) -> dict[str, np.ndarray]:
        if self._is_dict:
            if not isinstance(observations, Mapping):
                raise DatasetError("This dataset holds Dict observations: pass a dict of arrays.")
            missing = set(self._obs) - set(observations)
            if missing:
                raise DatasetError(
                    f"Observation keys {sorted(missing)} are missing from the batch."
                )
            arrays = {key: np.asarray(observations[key]) for key in self._obs}
        else:
            arrays = {"": np.asarray(observations)}
        for key, value in arrays.items():
            shape = self._obs[key].shape
            if value.shape != (n, *shape):
                name = f"observations[{key!r}]" if key else "observations"
                raise DatasetError(
                    f"{name} has shape {value.shape}; expected ({n}, {', '.join(map(str, shape))})"
                    " to match the observation space and the number of actions."
                )
        return arrays

    def add_round(self, rows: Mapping[str, Any], round_number: int) -> None:
        """Append a round's rows (:meth:`extend`'s keyword arguments) as round ``round_number``.

        What a trainer's round loop calls once per round, after the round's collection.
        """
        self.extend(**rows, round_number=round_number)

    def truncate_to_round(self, last_round: int) -> None:
        """Drop every sample collected after ``last_round`` (used when resuming a run)."""
        keep = int(np.searchsorted(self.rounds, last_round, side="right"))
        for column in self._all_columns():
            column.truncate(keep)

    def _all_columns(self) -> list[_Column]:
        columns = [*self._obs.values(), self._actions, *self._meta.values()]
        if self._costs is not None:
            columns.append(self._costs)
        return columns

    # ------------------------------------------------------------------ files and exports
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the dataset atomically (a uniquely named temporary file, fsync, then a rename).

        Two processes saving to one path never corrupt it: the file is always one writer's
        whole dataset.

        Args:
            path: Target file; ``.npz`` is appended when missing.

        Returns:
            The path written.
        """
        return write_dataset_file(self._arrays(), path)

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        observation_space: gym.Space[Any] | None = None,
        action_space: gym.Space[Any] | None = None,
        *,
        n_costs: int | EllipsisType | None = ...,
    ) -> AggregatedDataset:
        """Read a dataset written by :meth:`save` (``allow_pickle=False``: no code runs).

        The file is checked whole before anything is returned: its format, its header, the
        presence, lengths, shapes and dtypes of its arrays, finite values, labels and discrete
        observations inside their spaces (Box labels outside the bounds are kept: see
        :func:`dagger_gym.data.spaces.first_outside`), and, when given, its fit to the
        caller's spaces and cost-vector length (:func:`~dagger_gym.data.check_compatible`).

        Args:
            path: The ``.npz`` file.
            observation_space: The space to check the file against (and to use); default: the
                space recorded in the file.
            action_space: Likewise for actions.
            n_costs: The cost-vector length the caller needs (None: no costs); default: any.

        Returns:
            The dataset.

        Raises:
            FileNotFoundError: If there is no such file.
            DatasetError: If the file is not a dataset, is damaged, or does not fit; the
                message names the file and the problem.
        """
        return cls._from_arrays(read_dataset_file(path, observation_space, action_space, n_costs))

    def to_minari(
        self, dataset_id: str, *, env_id: str | None = None, **minari_kwargs: Any
    ) -> minari.MinariDataset:
        """Export to a Minari dataset, one episode per (round, episode) (needs ``minari``).

        See :func:`dagger_gym.data.minari_export.to_minari` for the layout.

        Args:
            dataset_id: The Minari id, ``(namespace/)name-v(version)``.
            env_id: The Gymnasium id of the task, recorded so Minari can recover the env.
            **minari_kwargs: Passed to ``minari.create_dataset_from_buffers`` (``author``,
                ``algorithm_name``, ``code_permalink``, ``description``, ...).

        Returns:
            The Minari dataset.
        """
        from dagger_gym.data.minari_export import to_minari

        return to_minari(self, dataset_id, env_id=env_id, **minari_kwargs)

    @classmethod
    def from_minari(
        cls,
        source: minari.MinariDataset | str,
        observation_space: gym.Space[Any] | None = None,
        action_space: gym.Space[Any] | None = None,
    ) -> AggregatedDataset:
        """Import a Minari dataset (one exported by :meth:`to_minari`, or any other).

        See :func:`dagger_gym.data.minari_export.from_minari`.

        Args:
            source: A ``MinariDataset``, or the id of a local one.
            observation_space: The space to check the data against (and to use).
            action_space: Likewise for the labels.

        Returns:
            The dataset.
        """
        from dagger_gym.data.minari_export import from_minari

        return cls._from_arrays(from_minari(source, observation_space, action_space))

    def _arrays(self) -> DatasetArrays:
        return DatasetArrays(
            observation_space=self.observation_space,
            action_space=self.action_space,
            n_costs=self.n_costs,
            observations={key: column.view() for key, column in self._obs.items()},
            actions=self.actions,
            meta={name: column.view() for name, column in self._meta.items()},
            costs=self.costs,
        )

    @classmethod
    def _from_arrays(cls, arrays: DatasetArrays) -> AggregatedDataset:
        """A dataset holding checked columns (see :mod:`dagger_gym.data.validation`)."""
        dataset = cls(arrays.observation_space, arrays.action_space, n_costs=arrays.n_costs)
        for key, column in dataset._obs.items():
            dataset._obs[key] = _Column.holding(arrays.observations[key], column.dtype)
        dataset._actions = _Column.holding(arrays.actions, dataset._actions.dtype)
        for name, column in dataset._meta.items():
            dataset._meta[name] = _Column.holding(arrays.meta[name], column.dtype)
        if dataset._costs is not None and arrays.costs is not None:
            dataset._costs = _Column.holding(arrays.costs, dataset._costs.dtype)
        return dataset
