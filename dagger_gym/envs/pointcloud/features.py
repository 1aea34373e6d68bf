"""Per-point features and the neighbour graph of a lidar point cloud.

The features are of the kind Munoz et al. (2009) computed for the VMR-Oakland scans that Ross
et al. 2011 classify (reference §4.2, "Table 1"): local shape descriptors from the covariance
of a point's k nearest neighbours at a few scales, and the point's height above the ground.
At each scale ``k`` of ``scales`` (the k nearest points, the point itself included), in this
order:

- ``l1_k``, ``l2_k``, ``l3_k``: the covariance's eigenvalues, sorted descending and divided by
  their sum (so each is in [0, 1] and they sum to 1): a line (wire, pole) has ``l1`` near 1, a
  plane (ground, facade) ``l1`` and ``l2`` near 1/2, a scatter (vegetation) all three near 1/3;
- ``normal_z_k``: the absolute z-component of the normal (the eigenvector of the smallest
  eigenvalue): near 1 on the ground, near 0 on a facade;
- ``tangent_z_k``: the absolute z-component of the tangent (the eigenvector of the largest
  eigenvalue): near 1 along a pole, near 0 along a wire.

Then ``height_above_ground``: z minus a robust ground estimate, the ``ground_percentile``-th
percentile of z in each ``cell`` x ``cell`` metre x-y cell, empty cells filled from their
neighbours, smoothed by a 3 x 3 median and interpolated bilinearly at the point.

No constant column is included (a learner adds its own bias); note that the three normalised
eigenvalues of a scale sum to 1. A degenerate neighbourhood (coincident points) gets
``l = 1/3`` each and both z-components ``1/sqrt(3)``, so every feature is finite.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from dagger_gym.envs.pointcloud.scene import CLASSES

__all__ = [
    "DEFAULT_SCALES",
    "FEATURE_NAMES",
    "estimate_ground_height",
    "feature_names",
    "neighbours",
    "point_features",
    "scene_statistics",
]

DEFAULT_SCALES = (10, 30)
"""Neighbourhood sizes (points) of the shape features."""
CHUNK = 16384
"""Points per batch of covariances (bounds the (chunk, k, 3) arrays)."""


def feature_names(scales: Sequence[int] = DEFAULT_SCALES) -> tuple[str, ...]:
    """The names of :func:`point_features`'s columns for ``scales``, in order."""
    names: list[str] = []
    for k in scales:
        names += [f"l1_k{k}", f"l2_k{k}", f"l3_k{k}", f"normal_z_k{k}", f"tangent_z_k{k}"]
    return (*names, "height_above_ground")


FEATURE_NAMES: tuple[str, ...] = feature_names(DEFAULT_SCALES)
"""The columns of ``point_features(points)`` (the default scales): 11 names."""


def _check_points(points: np.ndarray) -> np.ndarray:
    array = np.asarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3 or len(array) == 0:
        raise ValueError(
            f"points must be an (n, 3) array with n >= 1 (e.g. scan()'s points), got shape "
            f"{array.shape}."
        )
    if not np.isfinite(array).all():
        raise ValueError("points must be finite (e.g. scan()'s points), got NaN or inf.")
    return array


def _check_k(k: object, name: str, minimum: int, maximum: int) -> int:
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or not minimum <= k <= maximum:
        raise ValueError(
            f"{name} must be an int from {minimum} to {maximum} (the number of points here; "
            f"e.g. 10), got {k!r}."
        )
    return int(k)


def neighbours(points: np.ndarray, k: int) -> np.ndarray:
    """The k nearest neighbours of every point, the point itself excluded.

    Args:
        points: Positions, shape (n, 3).
        k: Neighbours per point (an int from 1 to n - 1, e.g. 10).

    Returns:
        Indices into ``points``, nearest first, shape (n, k) int64; row i never holds i (even
        when other points coincide with point i).

    Raises:
        ValueError: ``points`` is not an (n, 3) finite array or ``k`` is out of range.
    """
    array = _check_points(points)
    k = _check_k(k, "k", 1, len(array) - 1)
    _, index = cKDTree(array).query(array, k=k + 1)
    index = index.reshape(len(array), k + 1).astype(np.int64)
    drop = index == np.arange(len(array))[:, None]
    drop[~drop.any(axis=1), -1] = True
    order = np.argsort(drop, axis=1, kind="stable")[:, :k]
    return np.take_along_axis(index, order, axis=1)


def _shape_features(points: np.ndarray, index: np.ndarray) -> np.ndarray:
    """The five shape features of each point's neighbourhood ``points[index]``, (n, 5)."""
    out = np.empty((len(index), 5))
    for lo in range(0, len(index), CHUNK):
        rows = index[lo : lo + CHUNK]
        local = points[rows] - points[rows[:, 0], None]
        local -= local.mean(axis=1, keepdims=True)
        cov = np.einsum("mki,mkj->mij", local, local) / rows.shape[1]
        values, vectors = np.linalg.eigh(cov)
        values = np.maximum(values[:, ::-1], 0.0)
        total = values.sum(axis=1, keepdims=True)
        flat = total[:, 0] <= 1e-18
        block = out[lo : lo + CHUNK]
        block[:, :3] = values / np.where(flat[:, None], 1.0, total)
        block[:, 3] = np.abs(vectors[:, 2, 0])
        block[:, 4] = np.abs(vectors[:, 2, 2])
        block[flat, :3] = 1.0 / 3.0
        block[flat, 3:] = 1.0 / np.sqrt(3.0)
    return out


def estimate_ground_height(
    points: np.ndarray, cell: float = 2.0, ground_percentile: float = 5.0
) -> np.ndarray:
    """A robust estimate of the ground's height under every point, shape (n,).

    Args:
        points: Positions, shape (n, 3).
        cell: Side of the x-y grid's cells (positive metres, e.g. 2.0).
        ground_percentile: The percentile of z taken in a cell (0 to 100, e.g. 5.0).

    Returns:
        The ground's height at each point's (x, y) (metres).
    """
    array = _check_points(points)
    if not cell > 0:
        raise ValueError(f"cell must be positive metres (e.g. 2.0), got {cell!r}.")
    if not 0 <= ground_percentile <= 100:
        raise ValueError(
            f"ground_percentile must be from 0 to 100 (e.g. 5.0), got {ground_percentile!r}."
        )
    low = array[:, :2].min(axis=0)
    cells = np.floor((array[:, :2] - low) / cell).astype(np.int64)
    shape = (int(cells[:, 0].max()) + 1, int(cells[:, 1].max()) + 1)
    flat = cells[:, 0] * shape[1] + cells[:, 1]
    order = np.lexsort((array[:, 2], flat))
    counts = np.bincount(flat, minlength=shape[0] * shape[1])
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    filled = counts > 0
    pick = starts[filled] + np.floor(ground_percentile / 100 * (counts[filled] - 1)).astype(int)
    values = np.full(shape[0] * shape[1], np.nan)
    values[filled] = array[order[pick], 2]
    grid = values.reshape(shape)
    kernel = np.ones((3, 3))
    while np.isnan(grid).any():
        known = ~np.isnan(grid)
        total = ndimage.convolve(np.where(known, grid, 0.0), kernel, mode="constant")
        count = ndimage.convolve(known.astype(float), kernel, mode="constant")
        grow = ~known & (count > 0)
        grid[grow] = total[grow] / count[grow]
    grid = ndimage.median_filter(grid, size=3, mode="nearest")
    coords = ((array[:, :2] - low) / cell - 0.5).T
    return ndimage.map_coordinates(grid, coords, order=1, mode="nearest")


def point_features(
    points: np.ndarray,
    scales: Sequence[int] = DEFAULT_SCALES,
    *,
    cell: float = 2.0,
    ground_percentile: float = 5.0,
) -> np.ndarray:
    """The features of every point (see the module docstring, and :func:`feature_names`).

    Args:
        points: Positions, shape (n, 3).
        scales: Neighbourhood sizes, each an int from 3 to n (e.g. (10, 30)).
        cell: The ground grid's cell size (positive metres, e.g. 2.0).
        ground_percentile: The percentile of z that estimates a cell's ground (e.g. 5.0).

    Returns:
        Shape (n, 5 * len(scales) + 1) float32, finite, columns named by
        ``feature_names(scales)``.

    Raises:
        ValueError: An argument is out of range.
    """
    array = _check_points(points)
    if isinstance(scales, str | bytes) or not isinstance(scales, Sequence) or not scales:
        raise ValueError(
            f"scales must be a non-empty sequence of ints (e.g. (10, 30)), got {scales!r}."
        )
    ks = [_check_k(k, "each of scales", 3, len(array)) for k in scales]
    _, index = cKDTree(array).query(array, k=max(ks))
    index = index.reshape(len(array), max(ks))
    columns = [_shape_features(array, index[:, :k]) for k in ks]
    height = array[:, 2] - estimate_ground_height(array, cell, ground_percentile)
    features = np.column_stack([*columns, height]).astype(np.float32)
    return np.nan_to_num(features, nan=0.0, posinf=0.0, neginf=0.0)


def scene_statistics(labels: np.ndarray) -> dict[str, float]:
    """The share of each class among ``labels`` (fractions summing to 1).

    Args:
        labels: Class indices into ``CLASSES``, shape (n,) with n >= 1.

    Returns:
        ``{class name: share}`` for every class of ``CLASSES``, in order.

    Raises:
        ValueError: ``labels`` is empty, not 1-D, or holds a value outside 0..4.
    """
    array = np.asarray(labels)
    if array.ndim != 1 or len(array) == 0 or not np.issubdtype(array.dtype, np.integer):
        raise ValueError(
            f"labels must be a non-empty 1-D int array (e.g. scan()'s labels), got dtype "
            f"{array.dtype} and shape {array.shape}."
        )
    if array.min() < 0 or array.max() >= len(CLASSES):
        raise ValueError(
            f"labels must be class indices from 0 to {len(CLASSES) - 1}, got values from "
            f"{array.min()} to {array.max()}."
        )
    counts = np.bincount(array, minlength=len(CLASSES))
    return {name: float(c / len(array)) for name, c in zip(CLASSES, counts, strict=True)}
