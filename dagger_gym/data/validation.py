"""Checks that samples read from outside (a file, a Minari dataset) fit a dataset.

Every check raises :class:`~dagger_gym.data.errors.DatasetError` with a message that starts with
the source (the file's path, the Minari dataset's id), says what is wrong and, where there is
one, the fix.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import EllipsisType
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from dagger_gym.data.errors import DatasetError
from dagger_gym.data.spaces import first_outside, observation_layout, space_signature, subspaces

if TYPE_CHECKING:
    from dagger_gym.data.dataset import AggregatedDataset

__all__ = ["DatasetArrays", "check_compatible", "check_spaces", "validate_arrays"]

META_FIELDS = ("round", "episode", "step", "weight")


@dataclass
class DatasetArrays:
    """The columns of a dataset as plain arrays, before they become an AggregatedDataset.

    Attributes:
        observation_space: The space the observations belong to.
        action_space: The space the expert labels belong to.
        n_costs: Length of the cost vectors, or None.
        observations: Key -> array, in the keys of the observation layout ("" if not Dict).
        actions: The expert labels.
        meta: ``round``, ``episode``, ``step`` and ``weight`` arrays.
        costs: The cost vectors, or None.
    """

    observation_space: gym.Space[Any]
    action_space: gym.Space[Any]
    n_costs: int | None
    observations: dict[str, np.ndarray]
    actions: np.ndarray
    meta: dict[str, np.ndarray]
    costs: np.ndarray | None = None


def check_compatible(
    dataset: AggregatedDataset,
    observation_space: gym.Space[Any] | None = None,
    action_space: gym.Space[Any] | None = None,
    n_costs: int | EllipsisType | None = ...,
    source: str = "The dataset",
) -> None:
    """Refuse a dataset of another task, or with(out) the cost vectors a trainer needs.

    Args:
        dataset: The dataset to check.
        observation_space: The trainer's observation space (None: not checked).
        action_space: The trainer's action space (None: not checked).
        n_costs: The cost-vector length the trainer needs: an int for the cost-sensitive
            reductions (SEARN, AggreVaTe), None for a trainer that uses no costs, ``...``
            (the default) to accept either.
        source: How to name the dataset in the message (a path, "the dataset given to fit").

    Raises:
        DatasetError: Naming both spaces (the dataset's and the given one) that differ, or
            both cost-vector lengths.
    """
    check_spaces(
        dataset.observation_space,
        dataset.action_space,
        dataset.n_costs,
        observation_space,
        action_space,
        n_costs,
        source,
    )


def check_spaces(
    stored_observation_space: gym.Space[Any],
    stored_action_space: gym.Space[Any],
    stored_n_costs: int | None,
    observation_space: gym.Space[Any] | None,
    action_space: gym.Space[Any] | None,
    n_costs: int | EllipsisType | None,
    source: str,
) -> None:
    """:func:`check_compatible` on the parts of a dataset (before the dataset exists)."""
    problems = []
    for given, stored, name in (
        (observation_space, stored_observation_space, "observation"),
        (action_space, stored_action_space, "action"),
    ):
        if given is not None and space_signature(given) != space_signature(stored):
            problems.append(
                f"was collected with the {name} space {stored}, which does not fit the {name} "
                f"space {given} it is used with here"
            )
    if problems:
        raise DatasetError(
            f"{source} {' and '.join(problems)}; use it with an env of the task it was "
            "collected on (the same spaces)."
        )
    if n_costs is not ... and n_costs != stored_n_costs:
        raise DatasetError(f"{source} {_cost_mismatch(stored_n_costs, n_costs)}")


def _cost_mismatch(stored: int | None, expected: int | None) -> str:
    if stored is None:
        return (
            f"holds no cost vectors, but {expected} costs per sample (one per action) are needed "
            "here by a cost-sensitive reduction (SEARN, AggreVaTe); collect the dataset with "
            "such a trainer, or train on this one with DAgger or BC."
        )
    if expected is None:
        return (
            f"holds a cost vector of {stored} costs per sample, but this trainer uses none (it "
            "learns from expert labels alone); train on it with a cost-sensitive reduction "
            "(SEARN, AggreVaTe), or collect a dataset with this trainer."
        )
    return (
        f"holds {stored} costs per sample, but {expected} (one per action) are needed here; "
        "it was collected on a task with another number of actions."
    )


def validate_arrays(arrays: DatasetArrays, source: str) -> None:
    """Check lengths, shapes, dtypes and values of every column.

    Args:
        arrays: The columns.
        source: How to name the dataset in a message (its path).

    Raises:
        DatasetError: Naming the source, the column and the first bad sample.
    """
    _check_lengths(arrays, source)
    _check_shapes(arrays, source)
    _check_values(arrays, source)


def _columns(arrays: DatasetArrays) -> dict[str, np.ndarray]:
    columns = {f"obs/{key}": value for key, value in arrays.observations.items()}
    columns["actions"] = arrays.actions
    columns.update({f"meta/{name}": value for name, value in arrays.meta.items()})
    if arrays.costs is not None:
        columns["costs"] = arrays.costs
    return columns


def _check_lengths(arrays: DatasetArrays, source: str) -> None:
    lengths = {
        name: (len(value) if value.ndim else None) for name, value in _columns(arrays).items()
    }
    if len(set(lengths.values())) > 1:
        listed = ", ".join(f"{name}: {length}" for name, length in lengths.items())
        raise DatasetError(
            f"{source}: its arrays have different lengths ({listed}), so samples cannot be "
            "paired up; the data was damaged or edited. Write it again with "
            "AggregatedDataset.save, or use an earlier copy."
        )


def _check_shapes(arrays: DatasetArrays, source: str) -> None:
    n = len(arrays.actions)
    expected = {
        f"obs/{key}": (shape, dtype, f"the observation space {arrays.observation_space}")
        for key, (shape, dtype) in observation_layout(arrays.observation_space).items()
    }
    action_layout = observation_layout(arrays.action_space)[""]
    expected["actions"] = (*action_layout, f"the action space {arrays.action_space}")
    for name in META_FIELDS:
        kind = np.float32 if name == "weight" else np.int64
        expected[f"meta/{name}"] = ((), np.dtype(kind), "one number per sample")
    if arrays.n_costs is not None:
        expected["costs"] = (
            (arrays.n_costs,),
            np.dtype(np.float32),
            f"n_costs={arrays.n_costs} in the header",
        )
    for name, value in _columns(arrays).items():
        shape, dtype, reason = expected[name]
        if value.shape != (n, *shape):
            raise DatasetError(
                f"{source}: {name} has shape {value.shape}, but {reason} needs "
                f"{(n, *shape)}; the data does not belong to the spaces it names."
            )
        if not np.can_cast(value.dtype, dtype, casting="same_kind"):
            raise DatasetError(
                f"{source}: {name} holds {value.dtype} values, which do not convert to the "
                f"{dtype} that {reason} stores."
            )


def _check_values(arrays: DatasetArrays, source: str) -> None:
    for key, space in subspaces(arrays.observation_space).items():
        column = f"obs/{key}"
        _refuse_outside(space, arrays.observations[key], f"{source}: observation", column)
    _refuse_outside(arrays.action_space, arrays.actions, f"{source}: expert label", "actions")
    if arrays.costs is not None:
        _refuse_if(
            ~np.isfinite(arrays.costs).all(axis=1), arrays.costs, source, "costs", "NaN or inf"
        )
    weights = arrays.meta["weight"]
    _refuse_if(
        ~(np.isfinite(weights) & (weights >= 0)),
        weights,
        source,
        "meta/weight",
        "not a finite weight >= 0",
    )
    steps = arrays.meta["step"]
    _refuse_if(steps < 0, steps, source, "meta/step", "a negative step")
    rounds = arrays.meta["round"]
    # truncate_to_round and resuming bisect the rounds: they must not decrease.
    out_of_order = np.zeros(len(rounds), dtype=bool)
    out_of_order[1:] = np.diff(rounds) < 0
    _refuse_if(rounds < 0, rounds, source, "meta/round", "a negative round")
    problem = "below the round before it (rounds never decrease)"
    _refuse_if(out_of_order, rounds, source, "meta/round", problem)


def _refuse_outside(space: gym.Space[Any], values: np.ndarray, what: str, column: str) -> None:
    index = first_outside(space, values)
    if index is None:
        return
    value = values[index]
    finite = not np.issubdtype(values.dtype, np.floating) or bool(np.isfinite(value).all())
    problem = "outside" if finite else "NaN or inf, not a valid sample of"
    raise DatasetError(
        f"{what} {index} ({column}) is {_show(value)}, {problem} the space {space}. Drop or "
        "relabel such samples before saving; a learner cannot train on them."
    )


def _refuse_if(bad: np.ndarray, values: np.ndarray, source: str, column: str, problem: str) -> None:
    hits = np.flatnonzero(bad)
    if len(hits):
        raise DatasetError(
            f"{source}: {column}[{hits[0]}] is {_show(values[hits[0]])}: {problem} "
            f"({len(hits)} bad in all). The data was damaged or edited; write it again."
        )


def _show(value: Any) -> str:
    return np.array2string(np.asarray(value), threshold=8, edgeitems=3, precision=4)
