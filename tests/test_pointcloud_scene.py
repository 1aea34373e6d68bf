"""The synthetic urban lidar scenes (scene, lidar, features) of the point-cloud task."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dagger_gym.envs.pointcloud.features import (
    FEATURE_NAMES,
    feature_names,
    neighbours,
    point_features,
    scene_statistics,
)
from dagger_gym.envs.pointcloud.lidar import cast_rays, scan
from dagger_gym.envs.pointcloud.scene import (
    CLASSES,
    FACADE,
    GROUND,
    POLE,
    VEGETATION,
    WIRE,
    make_scene,
)

N = 20_000
SEEDS = range(5)


@pytest.fixture(scope="module")
def scans() -> dict[int, tuple[np.ndarray, np.ndarray]]:
    return {seed: scan(make_scene(seed), N, np.random.default_rng(seed)) for seed in SEEDS}


@pytest.fixture(scope="module")
def featurised(scans) -> tuple[np.ndarray, np.ndarray]:
    points, labels = scans[1]
    return point_features(points), labels


def test_same_seed_same_scan():
    a, b = make_scene(7), make_scene(7)
    for field in dataclasses.fields(a):
        assert np.array_equal(getattr(a, field.name), getattr(b, field.name)), field.name
    p1, l1 = scan(a, 3000, np.random.default_rng(7))
    p2, l2 = scan(b, 3000, np.random.default_rng(7))
    assert np.array_equal(p1, p2) and np.array_equal(l1, l2)


def test_different_seeds_differ(scans):
    a, b = make_scene(0), make_scene(1)
    assert a.box_min.shape != b.box_min.shape or not np.allclose(a.box_min, b.box_min)
    assert not np.allclose(scans[0][0], scans[1][0])


def test_scan_shapes_and_every_class(scans):
    for points, labels in scans.values():
        assert points.shape == (N, 3) and points.dtype == np.float32
        assert labels.shape == (N,) and labels.dtype == np.int64
        assert np.isfinite(points).all()
        counts = np.bincount(labels, minlength=len(CLASSES))
        assert len(counts) == len(CLASSES)
        assert counts.min() >= 40, counts  # wires and poles: at least a few dozen points


def test_class_shares_resemble_oakland(scans):
    shares = [scene_statistics(labels) for _, labels in scans.values()]
    mean = {name: np.mean([s[name] for s in shares]) for name in CLASSES}
    assert sum(mean.values()) == pytest.approx(1.0)
    assert 0.80 <= mean["ground"] + mean["facade"] <= 0.90, mean
    assert 0.10 <= mean["vegetation"] <= 0.15, mean
    assert 0.01 <= mean["pole"] <= 0.02, mean
    assert 0.005 <= mean["wire"] <= 0.01, mean


def test_density_falls_with_range():
    scene = make_scene(2)
    middle = len(scene.trajectory) // 2
    sensor = scene.trajectory[middle]
    parked = dataclasses.replace(scene, trajectory=scene.trajectory[middle : middle + 1])
    points, labels = scan(parked, N, np.random.default_rng(2))
    ground = np.hypot(*(points[labels == GROUND, :2] - sensor[:2]).T)
    edges = np.array([3.5, 6.0, 9.0, 13.0, 18.0])
    per_area = np.histogram(ground, edges)[0] / (np.pi * np.diff(edges**2))
    assert (np.diff(per_area) < 0).all(), per_area
    distance = np.linalg.norm(points - sensor, axis=1)
    shells = np.array([2.0, 5.0, 10.0, 20.0, 40.0])
    per_volume = np.histogram(distance, shells)[0] / np.diff(shells**3)
    assert (np.diff(per_volume) < 0).all(), per_volume


def test_cast_rays_hits_what_it_points_at():
    scene = make_scene(0)
    pole = int(np.flatnonzero(scene.cylinder_label == POLE)[0])
    base, top = scene.cylinder_start[pole], scene.cylinder_end[pole]
    x, y = 20.0, -2.0
    ground = float(scene.ground_height(np.array(x), np.array(y)))
    origins = np.array([[x, y, ground + 5.0], [base[0] - 1.0, base[1], base[2] + 2.0]])
    directions = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    t, labels = cast_rays(scene, origins, directions, np.random.default_rng(0))
    assert labels.tolist() == [GROUND, POLE]
    assert t[0] == pytest.approx(5.0, abs=1e-6)
    assert t[1] == pytest.approx(1.0 - scene.cylinder_radius[pole], abs=1e-6)
    assert top[2] > base[2] + 6.0
    sky = cast_rays(scene, origins[:1], np.array([[0.0, 0.0, 1.0]]), np.random.default_rng(0))
    assert sky[1].tolist() == [-1] and np.isinf(sky[0]).all()


def test_every_scene_has_poles_and_wires():
    for seed, length in [(0, 10.0), (5, 30.0), (11, 60.0), (123456, 120.0)]:
        kinds = set(make_scene(seed, street_length=length).cylinder_label.tolist())
        assert {POLE, WIRE, VEGETATION} <= kinds


def test_features_shape_and_finite(featurised):
    features, _ = featurised
    assert features.shape == (N, len(FEATURE_NAMES)) and features.dtype == np.float32
    assert np.isfinite(features).all()
    assert (features.std(axis=0) > 0).all()  # no constant column
    assert len(FEATURE_NAMES) == 11 and len(set(FEATURE_NAMES)) == 11
    assert feature_names((5,)) == (
        "l1_k5",
        "l2_k5",
        "l3_k5",
        "normal_z_k5",
        "tangent_z_k5",
        "height_above_ground",
    )
    eigen = features[:, :3]
    assert np.allclose(eigen.sum(axis=1), 1.0, atol=1e-5)
    assert (np.diff(eigen, axis=1) <= 1e-6).all()


def test_features_are_informative(featurised):
    features, labels = featurised
    column = {name: i for i, name in enumerate(FEATURE_NAMES)}

    def mean(name: str, label: int) -> float:
        return float(features[labels == label, column[name]].mean())

    assert mean("normal_z_k10", GROUND) > 0.9
    assert mean("normal_z_k10", FACADE) < 0.15
    assert mean("tangent_z_k10", POLE) > 0.8
    assert mean("tangent_z_k10", WIRE) < 0.4
    assert mean("l1_k10", WIRE) > mean("l1_k10", GROUND) + 0.1
    assert mean("l3_k10", VEGETATION) > 3 * mean("l3_k10", FACADE)
    assert abs(mean("height_above_ground", GROUND)) < 0.1
    assert mean("height_above_ground", WIRE) > 4.0


def test_features_degenerate_neighbourhoods():
    points = np.zeros((40, 3))
    points[20:] = [1.0, 2.0, 3.0]
    points[30:, 0] += np.linspace(0.0, 1.0, 10)  # a line among coincident points
    features = point_features(points, scales=(5, 12))
    assert features.shape == (40, 11) and np.isfinite(features).all()
    assert np.allclose(features[:5, :3], 1.0 / 3.0)


def test_neighbours_exclude_self():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(300, 3))
    points[10] = points[11]  # a duplicate: its twin is a neighbour, itself is not
    index = neighbours(points, 6)
    assert index.shape == (300, 6) and index.dtype == np.int64
    assert not (index == np.arange(300)[:, None]).any()
    assert index[10, 0] == 11 and index[11, 0] == 10
    distance = np.linalg.norm(points[:, None] - points[None], axis=2)
    np.fill_diagonal(distance, np.inf)
    expected = np.sort(distance, axis=1)[:, :6]
    got = np.linalg.norm(points[index] - points[:, None], axis=2)
    assert np.allclose(got, expected)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: scan(make_scene(0), 0, np.random.default_rng(0)), "n_points"),
        (lambda: scan(make_scene(0), 2.5, np.random.default_rng(0)), "n_points"),
        (lambda: scan(make_scene(0), True, np.random.default_rng(0)), "n_points"),
        (lambda: scan(make_scene(0), 10, 0), "rng"),
        (lambda: make_scene(-1), "seed"),
        (lambda: make_scene(0, street_length=0.0), "street_length"),
        (lambda: neighbours(np.zeros((5, 3)), 5), "k"),
        (lambda: neighbours(np.zeros((5, 2)), 2), "points"),
        (lambda: point_features(np.zeros((50, 3)), scales=(2,)), "scales"),
        (lambda: point_features(np.zeros((50, 3)), scales=()), "scales"),
        (lambda: scene_statistics(np.array([0, 5])), "labels"),
        (lambda: scene_statistics(np.array([], dtype=int)), "labels"),
    ],
)
def test_argument_errors(call, name):
    with pytest.raises(ValueError, match=name):
        call()
