"""Labelled scene graphs: a seeded scene, scanned, featurised and linked to its neighbours.

A split (``"train"``, ``"val"``, ``"test"``) is a disjoint range of scene seeds, so that a
scene met in training is never a test scene: scene ``i`` of a split is generated from seed
``SPLIT_SEEDS[split] + i``. :func:`scene_graph` is what both the env (one node per step) and the
batched inference machines (:mod:`dagger_gym.structured`) read, so they see the same graphs.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Literal

import numpy as np

from dagger_gym.envs.pointcloud.features import neighbours, point_features
from dagger_gym.envs.pointcloud.lidar import scan
from dagger_gym.envs.pointcloud.scene import CLASSES, make_scene
from dagger_gym.structured.graph import Graph

__all__ = ["SPLITS", "SPLIT_SEEDS", "ScanGraph", "Split", "scene_graph", "split_graphs"]

Split = Literal["train", "val", "test"]
SPLITS: tuple[Split, ...] = ("train", "val", "test")
"""The splits, each its own range of scene seeds."""
SPLIT_SEEDS: dict[str, int] = {"train": 0, "val": 1_000_000, "test": 2_000_000}
"""The first scene seed of each split (a million scenes apart)."""


@dataclass(frozen=True)
class ScanGraph:
    """One scanned scene: its points and its labelled k-nearest-neighbour graph."""

    points: np.ndarray
    graph: Graph
    seed: int


def check_split(split: str) -> str:
    """``split`` if it names a split, else a ValueError listing them."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {list(SPLITS)}, got {split!r}.")
    return split


@functools.lru_cache(maxsize=8)
def _cached(seed: int, n_points: int, k: int) -> ScanGraph:
    scene = make_scene(seed)
    points, labels = scan(scene, n_points, np.random.default_rng(seed))
    features = point_features(points)
    graph = Graph.from_neighbours(features, neighbours(points, k), len(CLASSES), labels)
    points.setflags(write=False)
    return ScanGraph(points, graph, seed)


def scene_graph(split: str, index: int, n_points: int = 20_000, k: int = 8) -> ScanGraph:
    """Scene ``index`` of ``split``: its points and its labelled graph (cached, read-only).

    Args:
        split: ``"train"``, ``"val"`` or ``"test"``.
        index: Which scene of the split (0, 1, ...).
        n_points: Lidar returns kept.
        k: Neighbours of each point (the graph joins a pair when either lists the other).
    """
    check_split(split)
    if index < 0:
        raise ValueError(f"index must be a scene number >= 0, got {index}.")
    return _cached(SPLIT_SEEDS[split] + int(index), int(n_points), int(k))


def split_graphs(
    split: str, n_scenes: int, n_points: int = 20_000, k: int = 8, first: int = 0
) -> list[Graph]:
    """The graphs of scenes ``first .. first + n_scenes - 1`` of ``split``."""
    return [scene_graph(split, first + i, n_points, k).graph for i in range(n_scenes)]
