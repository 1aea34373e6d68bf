"""``DaggerGym/QuadrotorForest-v0``: fly through a forest from on-board rangefinders (§5.5.1)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from dagger_gym.envs.quadrotor.actions import LateralActions
from dagger_gym.envs.quadrotor.base import QuadrotorBase, check_positive, check_steps
from dagger_gym.envs.quadrotor.control import attitude_command, euler_angles
from dagger_gym.envs.quadrotor.model import BODY_RADIUS, CONTROL_PERIOD
from dagger_gym.envs.quadrotor.planner import ForestPlanner, make_forest
from dagger_gym.envs.quadrotor.render import draw_forest
from dagger_gym.envs.quadrotor.sim import QuadrotorSim
from dagger_gym.info_keys import TASK_METRICS_KEY

__all__ = ["COLLISION_PENALTY", "QuadrotorForestEnv"]

COLLISION_PENALTY = 10.0
VELOCITY_GAIN = 3.0
"""The low-level controller's velocity gain, 1/s."""
ALTITUDE_GAIN = 4.0
"""Its altitude gain, 1/s^2."""


class QuadrotorForestEnv(QuadrotorBase):
    """Avoid trees at constant forward speed by commanding the lateral velocity.

    ## Description

    The task of Ross et al. (ICRA 2013), reference §5.5.1: a small drone flies forward at
    constant speed through a forest and only steers; it learns from a pilot's corrections. Here
    the drone is a MuJoCo quadrotor (:mod:`~dagger_gym.envs.quadrotor.model`), the forest
    ``n_trees`` static cylinders of radius ``tree_radius`` placed at random from the episode's
    seed (at least ``min_gap`` apart) between the start (x = 0) and the goal line
    (x = ``forest_length``), in a corridor ``|y| <= corridor_half_width``. A low-level
    controller (geometric attitude control and a rate loop on the four rotors) holds the
    altitude (1.5 m), the heading (+x) and the forward speed ``forward_speed``; the policy
    commands the lateral velocity, at 50 Hz.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: the lateral velocity command (+y, left) in units of
    ``max_lateral_speed`` (default 1.5 m/s); clipped to [-1, 1]. ``discrete_lateral=K`` makes
    it ``Discrete(K)`` (for SEARN's and AggreVaTe's cost-sensitive classifiers, reference §3.4):
    action ``k`` commands ``-1 + 2 k / (K - 1)`` of ``max_lateral_speed``, and the expert's
    label is the value nearest its command
    (:class:`~dagger_gym.envs.quadrotor.actions.LateralActions`).

    ## Observation Space

    ``Box(-1, 1, (n_rays + 7,), float32)``, on-board sensing only (no map, no trees'
    positions): ``n_rays`` (24) MuJoCo rangefinders on the drone, spread over a horizontal fan
    of ``fan_angle`` degrees (150) centred on its heading, right to left, each the distance to
    the first tree divided by ``max_range`` (8 m; 1 when nothing is hit within it); then the
    drone's world velocity divided by twice the larger of the two speeds, its roll, pitch and
    yaw divided by pi, and its lateral offset from the corridor's centre line divided by
    ``corridor_half_width`` (odometry: without it the corridor's edges, which end the episode,
    would be invisible, and most of a learner's failures would be leaving the corridor).

    ## Rewards

    The forward progress of the step (m); minus 10 when the step ends in a collision or
    outside the corridor.

    ## Starting State

    At x = 0, y uniform in [-1, 1] m, 1.5 m up, level, flying forward at ``forward_speed``.
    The forest is drawn from the env's random generator at each reset.

    ## Episode End

    Terminated when the drone touches a tree (a collision: the horizontal distance from its
    centre to a tree's axis below ``tree_radius`` + 0.17 m, the drone's radius, checked after
    every control step, in which it moves under 5 cm), leaves the corridor, or crosses the
    goal line; truncated after ``max_steps`` (default: twice the time to the goal, 2,000 steps
    for the default forest, which the id registers as ``max_episode_steps``; a longer or slower
    flight needs both: ``gymnasium.make(id, forest_length=60, max_episode_steps=4000)``). At the
    end
    ``info["task_metrics"]`` holds ``"distance"`` (forward distance flown, m),
    ``"collisions"`` (1.0 if the episode ended on a tree, else 0.0),
    ``"distance_per_collision"`` (distance / max(collisions, 1): over many episodes, report
    total distance / max(total collisions, 1), as the reference's distance between failures)
    and ``"success"`` (1.0 if it crossed the goal line without a collision).

    ## Arguments

    ``forward_speed`` (1.5 m/s), ``max_lateral_speed`` (1.5 m/s), ``forest_length`` (30 m),
    ``corridor_half_width`` (4 m), ``n_trees`` (40), ``tree_radius`` (0.25 m), ``min_gap``
    (1.4 m), ``n_rays`` (24), ``fan_angle`` (150 degrees), ``max_range`` (8 m), ``max_steps``,
    ``discrete_lateral`` (None: continuous; or the number of lateral velocity values),
    ``render_mode`` (``"rgb_array"``: a numpy drawing from above, see
    :mod:`~dagger_gym.envs.quadrotor.render`).

    The expert is privileged: ``env.unwrapped.expert_action()`` follows a lattice planner that
    sees the trees (:class:`~dagger_gym.envs.quadrotor.planner.ForestPlanner`).
    ``get_state()``/``set_state()`` clone MuJoCo's state, the forest and the generator.

    ## Version History

    - v0: Initial version.
    """

    task_metric_keys: tuple[str, ...] = (
        "distance",
        "collisions",
        "distance_per_collision",
        "success",
    )
    """The keys of ``info["task_metrics"]`` at an episode's end."""

    def __init__(
        self,
        forward_speed: float = 1.5,
        max_lateral_speed: float = 1.5,
        forest_length: float = 30.0,
        corridor_half_width: float = 4.0,
        n_trees: int = 40,
        tree_radius: float = 0.25,
        min_gap: float = 1.4,
        n_rays: int = 24,
        fan_angle: float = 150.0,
        max_range: float = 8.0,
        max_steps: int | None = None,
        discrete_lateral: int | None = None,
        render_mode: str | None = None,
    ) -> None:
        """Create the env; see the class docstring's Arguments section."""
        self.forward_speed = check_positive("forward_speed", forward_speed)
        self.max_lateral_speed = check_positive("max_lateral_speed", max_lateral_speed)
        self.forest_length = check_positive("forest_length", forest_length)
        self.corridor_half_width = check_positive("corridor_half_width", corridor_half_width)
        self.tree_radius = check_positive("tree_radius", tree_radius)
        self.min_gap = check_positive("min_gap", min_gap)
        self.max_range = check_positive("max_range", max_range)
        self.n_trees = check_steps("n_trees", n_trees, minimum=0)
        self.n_rays = check_steps("n_rays", n_rays)
        fan = check_positive("fan_angle", fan_angle)
        if fan > 360:
            raise ValueError(f"fan_angle is in degrees, at most 360, got {fan_angle!r}.")
        if self.forest_length <= 5.0:
            raise ValueError(
                f"forest_length must be > 5 m (trees start at 4 m), got {forest_length!r}."
            )
        if max_steps is None:
            max_steps = math.ceil(2 * self.forest_length / self.forward_speed / CONTROL_PERIOD)
        self._init_common(max_steps, render_mode)
        self.sim = QuadrotorSim(self.n_rays, math.radians(fan), self.n_trees, self.tree_radius)
        self.lateral_actions = LateralActions(discrete_lateral)
        self.action_space = self.lateral_actions.space
        self.observation_space = spaces.Box(-1.0, 1.0, (self.n_rays + 7,), np.float32)
        self.altitude = 1.5
        self.trees = np.zeros((0, 2))
        self.planner: ForestPlanner | None = None
        self._velocity_scale = 2.0 * max(self.forward_speed, self.max_lateral_speed)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Draw a forest and start at its edge.

        Raises:
            ValueError: For any option.
        """
        super().reset(seed=seed)
        if options:
            raise ValueError(f"QuadrotorForest takes no reset options, got {sorted(options)}.")
        rng = self.np_random
        self.trees = make_forest(
            rng, self.n_trees, self.forest_length, self.corridor_half_width,
            self.tree_radius, self.min_gap,
        )  # fmt: skip
        self.sim.place_trees(self.trees)
        self.planner = self._plan()
        start = np.array([0.0, rng.uniform(-1.0, 1.0), self.altitude])
        self.sim.reset(start, np.array([self.forward_speed, 0.0, 0.0]))
        self.steps, self._done = 0, False
        return self._observe(), {"distance": 0.0}

    def _plan(self) -> ForestPlanner:
        return ForestPlanner(
            self.trees, self.tree_radius, self.forest_length, self.corridor_half_width,
            self.forward_speed, self.max_lateral_speed,
        )  # fmt: skip

    def _observe(self) -> np.ndarray:
        sim = self.sim
        ranges = sim.ranges()
        rays = np.where((ranges < 0) | (ranges > self.max_range), 1.0, ranges / self.max_range)
        velocity = sim.velocity / self._velocity_scale
        attitude = np.array(euler_angles(sim.data.qpos[3:7])) / math.pi
        offset = sim.position[1:2] / self.corridor_half_width
        obs = np.concatenate((rays, velocity, attitude, offset))
        return np.clip(obs, -1.0, 1.0).astype(np.float32)

    def _collided(self) -> bool:
        if len(self.trees) == 0:
            return False
        offsets = self.trees - self.sim.position[:2]
        reach = self.tree_radius + BODY_RADIUS
        return bool(np.min(np.einsum("ij,ij->i", offsets, offsets)) < reach * reach)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Fly one control step (0.02 s) with the commanded lateral velocity.

        Raises:
            RuntimeError: Before the first reset or after the episode's end.
            ValueError: If the action is not one finite number (with ``discrete_lateral``:
                an integer of the action space).
        """
        self._require_running()
        command = self.lateral_actions.command(action) * self.max_lateral_speed
        sim = self.sim
        x_before = float(sim.position[0])
        velocity, position = sim.velocity, sim.position
        acceleration = (
            VELOCITY_GAIN * (self.forward_speed - velocity[0]),
            VELOCITY_GAIN * (command - velocity[1]),
            ALTITUDE_GAIN * (self.altitude - position[2]) - VELOCITY_GAIN * velocity[2],
        )
        sim.apply(*attitude_command(acceleration, sim.data.qpos[3:7]))
        self.steps += 1
        x, y = float(position[0]), float(position[1])
        collided = self._collided()
        outside = abs(y) > self.corridor_half_width
        arrived = x >= self.forest_length and not collided
        reward = x - x_before - (COLLISION_PENALTY if collided or outside else 0.0)
        terminated = collided or outside or arrived
        truncated = not terminated and self.steps >= self.max_steps
        info: dict[str, Any] = {"distance": x, "collided": collided, "left_corridor": outside}
        if terminated or truncated:
            self._done = True
            collisions = 1.0 if collided else 0.0
            info[TASK_METRICS_KEY] = {
                "distance": x,
                "collisions": collisions,
                "distance_per_collision": x / max(collisions, 1.0),
                "success": 1.0 if arrived else 0.0,
            }
        return self._observe(), float(reward), terminated, truncated, info

    def expert_action(self) -> Any:
        """The privileged expert: the lattice planner's lateral velocity.

        Returns:
            The command in units of ``max_lateral_speed``, float32 of shape (1,); with
            ``discrete_lateral``, the index of the nearest value (an int64 scalar).

        Raises:
            RuntimeError: Before the first reset.
        """
        if self.planner is None:
            raise RuntimeError("expert_action() needs a forest: call reset() first.")
        position = self.sim.position
        speed = self.planner.lateral_velocity(float(position[0]), float(position[1]))
        return self.lateral_actions.label(speed / self.max_lateral_speed)

    def _task_state(self) -> dict[str, Any]:
        # The planner is a function of the trees; it is never modified, so it is shared.
        return {"trees": self.trees, "planner": self.planner}

    def _restore_task(self, state: dict[str, Any]) -> None:
        self.trees = np.asarray(state["trees"], dtype=float)
        self.planner = state["planner"]

    def get_state(self) -> dict[str, Any]:
        """See :meth:`QuadrotorBase.get_state`; the planner is shared, not copied."""
        planner, self.planner = self.planner, None
        try:
            state = super().get_state()
        finally:
            self.planner = planner
        state["task"]["planner"] = planner
        return state

    def _draw(self) -> np.ndarray:
        return draw_forest(
            self.sim, self.trees, self.tree_radius, self.forest_length,
            self.corridor_half_width, self.max_range,
        )  # fmt: skip
