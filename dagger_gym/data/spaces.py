"""How the dataset stores the spaces it supports: array layouts, JSON records and value checks."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from dagger_gym.data.errors import DatasetError

__all__ = [
    "first_outside",
    "leaf_layout",
    "observation_layout",
    "space_from_json",
    "space_signature",
    "space_to_json",
    "subspaces",
]

Layout = tuple[tuple[int, ...], np.dtype[Any]]


def observation_layout(space: gym.Space[Any]) -> dict[str, Layout]:
    """Key -> (shape, dtype) of the stored observation arrays ("" for a non-Dict space)."""
    if isinstance(space, gym.spaces.Dict):
        layout = {}
        for key, subspace in space.spaces.items():
            if isinstance(subspace, gym.spaces.Dict):
                raise DatasetError(
                    f"Nested Dict observation spaces are not supported (key {key!r})."
                )
            layout[key] = leaf_layout(subspace)
        return layout
    return {"": leaf_layout(space)}


def leaf_layout(space: gym.Space[Any]) -> Layout:
    """The (shape, dtype) one sample of a non-Dict space is stored with."""
    if isinstance(space, gym.spaces.Discrete):
        return (), np.dtype(np.int64)
    if space.shape is None or space.dtype is None:
        raise DatasetError(f"Cannot store observations or actions of the space {space}.")
    return tuple(space.shape), np.dtype(space.dtype)


def subspaces(space: gym.Space[Any]) -> dict[str, gym.Space[Any]]:
    """Key -> leaf space, in the keys of :func:`observation_layout`."""
    if isinstance(space, gym.spaces.Dict):
        return dict(space.spaces)
    return {"": space}


def space_signature(space: gym.Space[Any]) -> Any:
    """What two spaces must share for samples of one to be valid samples of the other.

    Shapes and dtypes, and the number of choices of the discrete spaces (a label of
    ``Discrete(3)`` is no label of ``Discrete(2)``); Box bounds are not compared, since envs of
    one task differ in them (and samples outside the bounds are legal, see
    :func:`first_outside`).
    """
    if isinstance(space, gym.spaces.Dict):
        return ("Dict", {key: space_signature(sub) for key, sub in space.spaces.items()})
    if isinstance(space, gym.spaces.Discrete):
        return ("Discrete", int(space.n), int(space.start))
    if isinstance(space, gym.spaces.MultiDiscrete):
        return ("MultiDiscrete", space.nvec.tolist(), np.asarray(_start(space)).tolist())
    shape, dtype = leaf_layout(space)
    return (type(space).__name__, shape, str(dtype))


def first_outside(space: gym.Space[Any], values: np.ndarray) -> int | None:
    """Index of the first sample that cannot belong to ``space``, or None.

    Non-finite floats are refused in every space. Discrete, MultiDiscrete and MultiBinary
    samples must be valid choices (a label out of range indexes past the logits). Box samples
    outside ``low``/``high`` are accepted: experts and envs overshoot bounds (the env clips
    what it executes, and a Gaussian likelihood of such a label is well defined), so refusing
    them would make datasets that training itself wrote unreadable.
    """
    if len(values) == 0:
        return None
    flat = values.reshape(len(values), -1)
    bad = np.zeros(len(values), dtype=bool)
    if np.issubdtype(flat.dtype, np.floating):
        bad |= ~np.isfinite(flat).all(axis=1)
    if isinstance(space, gym.spaces.Discrete):
        low, high = space.start, space.start + space.n - 1
    elif isinstance(space, gym.spaces.MultiDiscrete):
        start = np.broadcast_to(np.asarray(_start(space)), space.nvec.shape).reshape(-1)
        low, high = start, start + space.nvec.reshape(-1) - 1
    elif isinstance(space, gym.spaces.MultiBinary):
        low, high = 0, 1
    else:
        low = high = None
    if low is not None:
        with np.errstate(invalid="ignore"):
            bad |= ((flat < low) | (flat > high) | (flat != np.round(flat))).any(axis=1)
    hits = np.flatnonzero(bad)
    return int(hits[0]) if len(hits) else None


def _start(space: gym.spaces.MultiDiscrete) -> Any:
    # MultiDiscrete gained ``start`` in Gymnasium 1.0; read it defensively.
    return getattr(space, "start", 0)


def space_to_json(space: gym.Space[Any]) -> dict[str, Any]:
    """A JSON-able record of a space, read back by :func:`space_from_json`."""
    if isinstance(space, gym.spaces.Dict):
        return {"type": "Dict", "spaces": {k: space_to_json(s) for k, s in space.spaces.items()}}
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
        return {
            "type": "MultiDiscrete",
            "nvec": space.nvec.tolist(),
            "dtype": str(space.dtype),
            "start": np.asarray(_start(space)).tolist(),
        }
    if isinstance(space, gym.spaces.MultiBinary):
        return {"type": "MultiBinary", "n": list(space.shape)}
    raise DatasetError(f"Cannot record the space {space} in a dataset file.")


def space_from_json(spec: dict[str, Any]) -> gym.Space[Any]:
    """The space a :func:`space_to_json` record describes.

    Raises:
        DatasetError: If the record is not a space description.
    """
    try:
        return _space_from_json(spec)
    except DatasetError:
        raise
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise DatasetError(
            f"{spec!r:.200} is not a space description ({type(exc).__name__}: {exc})"
        ) from exc


def _space_from_json(spec: dict[str, Any]) -> gym.Space[Any]:
    kind = spec["type"]
    if kind == "Dict":
        return gym.spaces.Dict({k: _space_from_json(s) for k, s in spec["spaces"].items()})
    if kind == "Box":
        dtype = np.dtype(spec["dtype"])
        low = np.asarray(spec["low"], dtype=dtype).reshape(spec["shape"])
        high = np.asarray(spec["high"], dtype=dtype).reshape(spec["shape"])
        return gym.spaces.Box(low, high, dtype=dtype)
    if kind == "Discrete":
        return gym.spaces.Discrete(spec["n"], start=spec.get("start", 0))
    if kind == "MultiDiscrete":
        extra = {"start": spec["start"]} if "start" in spec else {}  # format 1 files lack it
        return gym.spaces.MultiDiscrete(spec["nvec"], dtype=spec.get("dtype", "int64"), **extra)
    if kind == "MultiBinary":
        return gym.spaces.MultiBinary(spec["n"])
    raise DatasetError(f"unknown space type {kind!r}")
