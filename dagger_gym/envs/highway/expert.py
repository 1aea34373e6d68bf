"""The privileged expert of ``DaggerGym/Highway-v0``: IDM and MOBIL decisions for the ego vehicle.

highway-env's traffic drives by two models: the Intelligent Driver Model (IDM; Treiber, Hennecke
& Helbing, 2000) chooses an acceleration from the gap and the speed difference to the vehicle
ahead, and MOBIL (Minimizing Overall Braking Induced by Lane changes; Kesting, Treiber &
Helbing, 2007) changes lane when that raises the vehicle's IDM acceleration by a margin
without making the new follower brake hard. The expert applies the same models, with
highway-env's own parameters (:class:`~highway_env.vehicle.behavior.IDMVehicle`), to the ego
vehicle's true state, and maps the decision to a meta-action:

1. if no lane change is under way and MOBIL accepts a side lane, ``LANE_LEFT`` or
   ``LANE_RIGHT`` toward it (the lane with the larger IDM acceleration if both qualify);
2. otherwise the IDM acceleration toward the top set-point decides the speed: ``SLOWER``
   below ``-brake_threshold``, ``FASTER`` above ``accelerate_threshold`` (when a faster
   set-point exists), else ``IDLE``. During a lane change, as :meth:`IDMVehicle.act` does,
   the lower of the current and the target lane's accelerations counts.

The models are evaluated on a probe: an ``IDMVehicle`` built at the ego vehicle's state, on a
shallow copy of the road whose vehicle list holds the probe in the ego vehicle's place. The
simulation (vehicles, lists, random generator) is only read, never changed.
"""

from __future__ import annotations

import copy

from highway_env.envs.common.action import DiscreteMetaAction
from highway_env.road.road import LaneIndex, Road
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import MDPVehicle

__all__ = ["ACTIONS", "IDMMobilExpert"]

ACTIONS = {name: index for index, name in DiscreteMetaAction.ACTIONS_ALL.items()}
"""Meta-action indices by name: LANE_LEFT 0, IDLE 1, LANE_RIGHT 2, FASTER 3, SLOWER 4."""


class IDMMobilExpert:
    """IDM/MOBIL decisions for an ego :class:`MDPVehicle`, as meta-action indices.

    Args:
        accelerate_threshold: IDM acceleration [m/s^2] above which the expert asks for the
            next faster set-point.
        brake_threshold: IDM deceleration [m/s^2] beyond which it asks for a slower one.
    """

    def __init__(self, accelerate_threshold: float = 0.5, brake_threshold: float = 0.5) -> None:
        """Create the expert; see the class docstring."""
        if accelerate_threshold < 0 or brake_threshold < 0:
            raise ValueError(
                "accelerate_threshold and brake_threshold are magnitudes in m/s^2 and must be "
                f">= 0, got {accelerate_threshold} and {brake_threshold}."
            )
        self.accelerate_threshold = accelerate_threshold
        self.brake_threshold = brake_threshold

    def __call__(self, ego: MDPVehicle, road: Road) -> int:
        """The meta-action index the IDM/MOBIL rule chooses for ``ego`` on ``road``."""
        probe = _probe(ego, road)
        if ego.lane_index == ego.target_lane_index:
            front, _ = probe.road.neighbour_vehicles(probe, ego.lane_index)
            if front is not None and front.speed < ego.target_speeds[0]:
                # The leader is slower than the slowest set-point, so the ego vehicle cannot
                # follow it: leave for any side lane MOBIL finds safe, even without a gain.
                probe.LANE_CHANGE_MIN_ACC_GAIN = 0.0
            lane = _mobil_lane(probe)
            if lane is not None:
                left = lane[2] < ego.lane_index[2]
                return ACTIONS["LANE_LEFT"] if left else ACTIONS["LANE_RIGHT"]
        acceleration = _idm_acceleration(probe, ego.lane_index)
        if ego.target_lane_index != ego.lane_index:
            acceleration = min(acceleration, _idm_acceleration(probe, ego.target_lane_index))
        if acceleration < -self.brake_threshold:
            return ACTIONS["SLOWER"]
        if (
            acceleration > self.accelerate_threshold
            and ego.speed_index < ego.target_speeds.size - 1
        ):
            return ACTIONS["FASTER"]
        return ACTIONS["IDLE"]


def _probe(ego: MDPVehicle, road: Road) -> IDMVehicle:
    # An IDM vehicle at the ego's state whose desired speed is the ego's top set-point; it
    # sits on a shallow copy of the road so that neighbour searches see it, not the ego.
    probe = IDMVehicle(
        road,
        ego.position,
        heading=ego.heading,
        speed=ego.speed,
        target_lane_index=ego.lane_index,
        target_speed=float(ego.target_speeds[-1]),
        route=ego.route,
        timer=0.0,
    )
    probe_road = copy.copy(road)
    probe_road.vehicles = [probe if vehicle is ego else vehicle for vehicle in road.vehicles]
    probe.road = probe_road
    return probe


def _idm_acceleration(probe: IDMVehicle, lane_index: LaneIndex) -> float:
    front, rear = probe.road.neighbour_vehicles(probe, lane_index)
    return float(probe.acceleration(ego_vehicle=probe, front_vehicle=front, rear_vehicle=rear))


def _mobil_lane(probe: IDMVehicle) -> LaneIndex | None:
    # IDMVehicle.change_lane_policy without its timer: the expert decides at every step.
    if abs(probe.speed) < 1:
        return None
    network = probe.road.network
    best, best_acceleration = None, float("-inf")
    for lane_index in network.side_lanes(probe.lane_index):
        if not network.get_lane(lane_index).is_reachable_from(probe.position):
            continue
        if not probe.mobil(lane_index):
            continue
        acceleration = _idm_acceleration(probe, lane_index)
        if acceleration > best_acceleration:
            best, best_acceleration = lane_index, acceleration
    return best
