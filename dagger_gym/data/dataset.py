"""The aggregated dataset D of DAgger (reference Algorithm 4.1: D <- D U D_i).

Append-only, with amortised O(1) appends (capacity doubles), observations kept in their own
dtype (uint8 images stay uint8, so a million 84x84 frames cost 7 GB and not 28 GB), Dict
observations held key by key, and per-sample bookkeeping: the round, episode and step a sample
comes from, a weight, and optionally a cost vector (one cost per action, for the cost-sensitive
reductions: SEARN, AggreVaTe). Saved with ``numpy.savez`` and read with
``numpy.load(allow_pickle=False)``: a dataset file never runs code.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["AggregatedDataset", "DatasetError"]

_FORMAT_VERSION = 1
_META_FIELDS = ("round", "episode", "step", "weight")


class DatasetError(ValueError):
    """A dataset file or a batch of samples that does not fit the dataset."""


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

    def view(self) -> np.ndarray:
        return self.data[: self.size]

    def truncate(self, size: int) -> None:
        self.size = min(self.size, size)


def _observation_layout(space: gym.Space[Any]) -> dict[str, tuple[tuple[int, ...], np.dtype[Any]]]:
    """Key -> (shape, dtype) of the stored observation arrays ("" for a non-Dict space)."""
    if isinstance(space, gym.spaces.Dict):
        layout = {}
        for key, subspace in space.spaces.items():
            if isinstance(subspace, gym.spaces.Dict):
                raise DatasetError(
                    f"Nested Dict observation spaces are not supported (key {key!r})."
                )
            layout[key] = _leaf_layout(subspace)
        return layout
    return {"": _leaf_layout(space)}


def _leaf_layout(space: gym.Space[Any]) -> tuple[tuple[int, ...], np.dtype[Any]]:
    if isinstance(space, gym.spaces.Discrete):
        return (), np.dtype(np.int64)
    if space.shape is None or space.dtype is None:
        raise DatasetError(f"Cannot store observations or actions of the space {space}.")
    return tuple(space.shape), np.dtype(space.dtype)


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
            for key, (shape, dtype) in _observation_layout(observation_space).items()
        }
        action_shape, action_dtype = _leaf_layout(action_space)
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
        meta_values = {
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

    # ------------------------------------------------------------------ saving
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the dataset atomically (a temporary file, then a rename).

        Args:
            path: Target file; ``.npz`` is appended when missing.

        Returns:
            The path written.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, np.ndarray] = {
            f"obs/{key}": column.view() for key, column in self._obs.items()
        }
        arrays["actions"] = self.actions
        arrays.update({f"meta/{name}": column.view() for name, column in self._meta.items()})
        if self._costs is not None:
            arrays["costs"] = self._costs.view()
        header = {
            "format_version": _FORMAT_VERSION,
            "is_dict": self._is_dict,
            "n_costs": self.n_costs,
            "observation_space": _space_to_json(self.observation_space),
            "action_space": _space_to_json(self.action_space),
        }
        arrays["header"] = np.array(json.dumps(header))
        temporary = path.with_name(f".{path.name}.tmp")
        with open(temporary, "wb") as handle:
            np.savez(handle, **arrays)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, path)
        return path

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        observation_space: gym.Space[Any] | None = None,
        action_space: gym.Space[Any] | None = None,
    ) -> AggregatedDataset:
        """Read a dataset written by :meth:`save` (``allow_pickle=False``: no code runs).

        Args:
            path: The ``.npz`` file.
            observation_space: The space to check the file against (and to use); default: the
                space recorded in the file.
            action_space: Likewise for actions.

        Returns:
            The dataset.

        Raises:
            DatasetError: If the file is not a dataset or does not fit the given spaces.
        """
        path = Path(path)
        if not path.exists() and path.with_name(path.name + ".npz").exists():
            path = path.with_name(path.name + ".npz")
        with np.load(path, allow_pickle=False) as archive:
            if "header" not in archive.files:
                raise DatasetError(f"{path} is not a dagger-gym dataset (no header).")
            header = json.loads(str(archive["header"]))
            stored_obs_space = _space_from_json(header["observation_space"])
            stored_action_space = _space_from_json(header["action_space"])
            for given, stored, name in (
                (observation_space, stored_obs_space, "observation"),
                (action_space, stored_action_space, "action"),
            ):
                if given is not None and _leaf_signature(given) != _leaf_signature(stored):
                    raise DatasetError(
                        f"The dataset in {path} was collected with the {name} space {stored}, "
                        f"which does not fit {given}; load it with an env of the same task."
                    )
            dataset = cls(
                observation_space or stored_obs_space,
                action_space or stored_action_space,
                n_costs=header["n_costs"],
            )
            for key, column in dataset._obs.items():
                column.extend(archive[f"obs/{key}"])
            dataset._actions.extend(archive["actions"])
            for name, column in dataset._meta.items():
                column.extend(archive[f"meta/{name}"])
            if dataset._costs is not None:
                dataset._costs.extend(archive["costs"])
        return dataset


def _leaf_signature(space: gym.Space[Any]) -> Any:
    return {key: (shape, str(dtype)) for key, (shape, dtype) in _observation_layout(space).items()}


def _space_to_json(space: gym.Space[Any]) -> dict[str, Any]:
    if isinstance(space, gym.spaces.Dict):
        return {"type": "Dict", "spaces": {k: _space_to_json(s) for k, s in space.spaces.items()}}
    if isinstance(space, gym.spaces.Box):
        return {
            "type": "Box",
            "low": space.low.tolist(),
            "high": space.high.tolist(),
            "shape": list(space.shape),
            "dtype": str(space.dtype),
        }
    if isinstance(space, gym.spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, gym.spaces.MultiDiscrete):
        return {"type": "MultiDiscrete", "nvec": space.nvec.tolist()}
    if isinstance(space, gym.spaces.MultiBinary):
        return {"type": "MultiBinary", "n": list(space.shape)}
    raise DatasetError(f"Cannot record the space {space} in a dataset file.")


def _space_from_json(spec: dict[str, Any]) -> gym.Space[Any]:
    kind = spec["type"]
    if kind == "Dict":
        return gym.spaces.Dict({k: _space_from_json(s) for k, s in spec["spaces"].items()})
    if kind == "Box":
        dtype = np.dtype(spec["dtype"])
        low = np.asarray(spec["low"], dtype=dtype).reshape(spec["shape"])
        high = np.asarray(spec["high"], dtype=dtype).reshape(spec["shape"])
        return gym.spaces.Box(low, high, dtype=dtype)  # type: ignore[arg-type]
    if kind == "Discrete":
        return gym.spaces.Discrete(spec["n"], start=spec.get("start", 0))
    if kind == "MultiDiscrete":
        return gym.spaces.MultiDiscrete(spec["nvec"])
    if kind == "MultiBinary":
        return gym.spaces.MultiBinary(spec["n"])
    raise DatasetError(f"Unknown space type {kind!r} in a dataset file.")
