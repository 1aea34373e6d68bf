"""highway-env's kinematics observation, computed with numpy instead of pandas.

highway-env's :class:`~highway_env.envs.common.observation.KinematicObservation` builds two
pandas data frames at every step, which costs about as much as simulating one second of
traffic in the ``highway-fast`` configuration. :class:`FastKinematicObservation` returns the
same array (the same vehicles, features, normalisation and clipping, bit for bit; the tests
compare the two) for the configuration this task uses: the features ``presence, x, y, vx, vy``,
coordinates relative to the ego vehicle, the closest vehicles first, and no vehicles behind.
"""

from __future__ import annotations

import numpy as np
from highway_env.envs.common.observation import KinematicObservation
from highway_env.road.lane import AbstractLane
from highway_env.vehicle.kinematics import Vehicle

__all__ = ["FEATURES", "FastKinematicObservation"]

FEATURES = ("presence", "x", "y", "vx", "vy")
"""The features of each observed vehicle, in order."""


class FastKinematicObservation(KinematicObservation):
    """The kinematics of the ego vehicle and its closest neighbours, as a ``(count, 5)`` array.

    Row 0 is the ego vehicle in absolute coordinates; the next rows are the closest vehicles
    ahead or alongside (by longitudinal distance), relative to the ego vehicle; missing rows are
    zeros. ``x, y, vx, vy`` are mapped linearly to [-1, 1] from ±5 ``MAX_SPEED`` (x), ±the
    road's width (y) and ±2 ``MAX_SPEED`` (velocities), then clipped, as highway-env does.
    """

    def __init__(self, env: object, vehicles_count: int = 5, **kwargs: object) -> None:
        """Observe ``vehicles_count`` vehicles (the ego vehicle included) of ``env``."""
        unsupported = {"absolute", "normalize", "clip", "see_behind", "order", "features"}
        unsupported &= {key for key, value in kwargs.items() if value is not None}
        if unsupported:
            raise ValueError(
                f"FastKinematicObservation supports only highway-env's default kinematics "
                f"options; remove {sorted(unsupported)} from the observation config."
            )
        super().__init__(env, features=list(FEATURES), vehicles_count=vehicles_count)
        self._ranges_cache: tuple[np.ndarray, np.ndarray] | None = None

    def _ranges(self) -> tuple[np.ndarray, np.ndarray]:
        # The lower bounds and widths of x, y, vx, vy, as normalize_obs computes them.
        if self._ranges_cache is None:
            lanes = self.env.road.network.all_side_lanes(self.observer_vehicle.lane_index)
            width = AbstractLane.DEFAULT_WIDTH * len(lanes)
            low = np.array([-5.0, 0.0, -2.0, -2.0]) * Vehicle.MAX_SPEED
            low[1] = -width
            self._ranges_cache = (low, -2.0 * low)
        return self._ranges_cache

    def observe(self) -> np.ndarray:
        """The observation as float32, shape ``(vehicles_count, 5)``."""
        obs = np.zeros((self.vehicles_count, len(FEATURES)))
        road = self.env.road
        if not road:
            return obs.astype(np.float32)
        ego = self.observer_vehicle
        neighbours = road.close_objects_to(
            ego,
            self.env.PERCEPTION_DISTANCE,
            count=self.vehicles_count - 1,
            see_behind=False,
            sort=True,
        )
        ego_state = np.array([ego.position[0], ego.position[1], *ego.velocity])
        rows = [ego_state]
        rows += [
            np.array([v.position[0], v.position[1], *v.velocity]) - ego_state
            for v in neighbours[-self.vehicles_count + 1 :]
        ]
        n_rows = len(rows)
        low, span = self._ranges()
        # y = -1 + (v - low) * 2 / span: highway-env's utils.lmap, in its order of operations.
        scaled = -1.0 + (np.stack(rows) - low) * 2.0 / span
        obs[:n_rows, 0] = 1.0
        obs[:n_rows, 1:] = np.clip(scaled, -1.0, 1.0)
        return obs.astype(np.float32)
