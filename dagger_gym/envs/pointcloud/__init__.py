"""3-D point-cloud classification of synthetic urban lidar scans (reference §4.2, "Table 1").

The structured-prediction task of Ross et al. 2011 ("Learning message-passing inference
machines for structured prediction", CVPR 2011) on a synthetic stand-in for the VMR-Oakland
data set (Munoz et al. 2009): label every point of a street scan one of
:data:`~dagger_gym.envs.pointcloud.scene.CLASSES` (vegetation, wire, pole, ground, facade), each
point's prediction depending on its neighbours' in a k-nearest-neighbour graph.

The family's files by role (see ``docs/adding-a-task.md``): no dynamics, since the world does
not move;

- the world: :mod:`~dagger_gym.envs.pointcloud.scene` (a street's ground, facades, poles,
  wires and vegetation, and the sensor's path, generated from a seed);
- the sensor: :mod:`~dagger_gym.envs.pointcloud.lidar` (a rotating multi-beam lidar scanning
  the scene, ray-primitive intersections in numpy);
- the inputs: :mod:`~dagger_gym.envs.pointcloud.features` (per-point shape and height features
  and the neighbour graph);
- the graphs: :mod:`~dagger_gym.envs.pointcloud.scenes` (scene ``i`` of a split scanned,
  featurised and linked, what the env and the batched inference machines both read);
- the env: :mod:`~dagger_gym.envs.pointcloud.env` (``DaggerGym/PointCloud-v0``); the frames:
  :mod:`~dagger_gym.envs.pointcloud.render`; the id: ``registration.py``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from dagger_gym.envs.pointcloud.lidar import (
    BEAM_ELEVATIONS,
    MAX_RANGE,
    RANGE_NOISE,
    cast_rays,
    firing_rays,
    scan,
)
from dagger_gym.envs.pointcloud.scene import (
    CLASSES,
    FACADE,
    GROUND,
    POLE,
    SENSOR_HEIGHT,
    VEGETATION,
    WIRE,
    Scene,
    make_scene,
)

if TYPE_CHECKING:
    from dagger_gym.envs.pointcloud.features import (
        DEFAULT_SCALES,
        FEATURE_NAMES,
        estimate_ground_height,
        feature_names,
        neighbours,
        point_features,
        scene_statistics,
    )

_LAZY = {
    "DEFAULT_SCALES",
    "FEATURE_NAMES",
    "estimate_ground_height",
    "feature_names",
    "neighbours",
    "point_features",
    "scene_statistics",
}
"""Names of :mod:`~dagger_gym.envs.pointcloud.features`, imported on first use: it imports
scipy (its k-d tree, about 27 MiB), which ``import dagger_gym`` (registering the ids imports
this package) does not need."""


def __getattr__(name: str) -> Any:
    """The feature functions from :mod:`~dagger_gym.envs.pointcloud.features`, lazily."""
    if name in _LAZY:
        from dagger_gym.envs.pointcloud import features

        return getattr(features, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BEAM_ELEVATIONS",
    "CLASSES",
    "DEFAULT_SCALES",
    "FACADE",
    "FEATURE_NAMES",
    "GROUND",
    "MAX_RANGE",
    "POLE",
    "RANGE_NOISE",
    "SENSOR_HEIGHT",
    "VEGETATION",
    "WIRE",
    "Scene",
    "cast_rays",
    "estimate_ground_height",
    "feature_names",
    "firing_rays",
    "make_scene",
    "neighbours",
    "point_features",
    "scan",
    "scene_statistics",
]
