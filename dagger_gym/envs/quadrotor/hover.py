"""``DaggerGym/QuadrotorHover-v0`` and ``DaggerGym/QuadrotorWaypoints-v0`` (reference §5.5.1)."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from dagger_gym.envs.quadrotor.base import QuadrotorBase, check_positive, check_steps
from dagger_gym.envs.quadrotor.control import MAX_COLLECTIVE, MAX_RATE
from dagger_gym.envs.quadrotor.expert import (
    MAX_POSITION_ERROR,
    POSITION_GAIN,
    VELOCITY_GAIN,
    hover_action,
)
from dagger_gym.envs.quadrotor.render import draw_hover
from dagger_gym.envs.quadrotor.sim import QuadrotorSim
from dagger_gym.info_keys import TASK_METRICS_KEY

# The expert's gains moved to expert.py; they are still importable from here.
__all__ = [
    "FLIGHT_BOX",
    "HOVER_TARGET",
    "MAX_POSITION_ERROR",
    "POSITION_GAIN",
    "VELOCITY_GAIN",
    "QuadrotorHoverEnv",
    "left_flight",
    "waypoint_course",
]

HOVER_TARGET = (0.0, 0.0, 1.5)
HOLD_STEPS = 50
"""Hover is held when the position error stays below ``hold_radius`` for the last 1 s."""
FLIGHT_BOX = ((-3.5, -3.5, 0.1), (3.5, 3.5, 4.0))
"""Leaving this box (m), or flipping over, ends the episode as a failure."""


def waypoint_course(n_waypoints: int, rng: np.random.Generator) -> np.ndarray:
    """A waypoint course: the start and ``n_waypoints`` points, shape ``(n_waypoints + 1, 3)``.

    The start is ``HOVER_TARGET``; the points are uniform in [-2, 2]^2 x [1, 2.5] m, each at
    least 1 m from the one before.
    """
    points = [np.array(HOVER_TARGET)]
    while len(points) <= n_waypoints:
        point = rng.uniform((-2.0, -2.0, 1.0), (2.0, 2.0, 2.5))
        if np.linalg.norm(point - points[-1]) >= 1.0:
            points.append(point)
    return np.array(points)


def left_flight(sim: QuadrotorSim) -> bool:
    """Whether the drone has left ``FLIGHT_BOX`` or flipped over (a failure)."""
    position = sim.position
    outside = bool(np.any(position < FLIGHT_BOX[0]) or np.any(position > FLIGHT_BOX[1]))
    return outside or bool(sim.rotation()[2, 2] < 0.0)


class QuadrotorHoverEnv(QuadrotorBase):
    """Hold a hover point, or fly through waypoints, commanding collective thrust and body rates.

    ## Description

    A MuJoCo quadrotor (:mod:`~dagger_gym.envs.quadrotor.model`: 0.8 kg, four rotors, 500 Hz
    physics under a 50 Hz control step). ``task="hover"`` (``DaggerGym/QuadrotorHover-v0``):
    return to and hold (0, 0, 1.5) from a perturbed start. ``task="waypoints"``
    (``DaggerGym/QuadrotorWaypoints-v0``): reach ``n_waypoints`` random points in turn, each
    within ``reach_radius``.

    ## Action Space

    ``Box(-1, 1, (4,), float32)``: collective thrust and body rates (roll, pitch, yaw), the
    command of a racing pilot. Thrust ``(a0 + 1) / 2 * 2 m g`` (0 is the hover thrust), rates
    ``a[1:] * 4`` rad/s. An inner rate loop (:class:`~dagger_gym.envs.quadrotor.control.
    RateController`) maps them to the four rotor thrusts, held for the control step.

    ## Observation Space

    ``Box(-inf, inf, (18,), float32)``: the target minus the position (m), the world velocity
    (m/s), the body-to-world rotation matrix (row-major, 9) and the body rates (rad/s).

    ## Rewards

    Hover: minus the position error (m) at each step. Waypoints: the decrease of the distance
    to the current waypoint, plus 1 at each waypoint reached. -10 on a failure.

    ## Starting State

    Hover: within ``start_offset`` (0.5 m) of the target on each axis, velocity within
    0.3 m/s, tilted up to about 10 degrees, rates within 0.5 rad/s. Waypoints: level at rest
    at (0, 0, 1.5); the waypoints uniform in [-2, 2] x [-2, 2] x [1, 2.5], each at least 1 m
    from the previous one.

    ## Episode End

    Terminated on a failure (leaving the box [-3.5, 3.5]^2 x [0.1, 4] m, or flipping over) or, for
    waypoints, when the last one is reached; truncated after ``max_steps`` (250 for hover, 750 for
    waypoints), which the ids register as ``max_episode_steps`` (a longer episode needs both:
    ``gymnasium.make(id, max_steps=n, max_episode_steps=n)``). ``info["task_metrics"]``: hover:
    ``"success"`` (1.0 if the error stayed below ``hold_radius``, 0.1 m, over the last 50 steps) and
    ``"mean_position_error"``; waypoints: ``"success"`` (all reached) and ``"waypoints_reached"``.

    ## Arguments

    ``task``, ``max_steps``, ``start_offset``, ``hold_radius``, ``n_waypoints`` (4),
    ``reach_radius`` (0.25 m), ``render_mode`` (``"rgb_array"``: top and side views drawn
    with numpy). The expert is privileged: ``env.unwrapped.expert_action()`` is a geometric
    controller (Lee et al. 2010) on the true state. ``get_state()``/``set_state()`` clone the
    MuJoCo state, the targets and the generator.

    ## Version History

    - v0: Initial version.
    """

    def __init__(
        self,
        task: str = "hover",
        max_steps: int | None = None,
        start_offset: float = 0.5,
        hold_radius: float = 0.1,
        n_waypoints: int = 4,
        reach_radius: float = 0.25,
        render_mode: str | None = None,
    ) -> None:
        """Create the env; see the class docstring's Arguments section."""
        if task not in ("hover", "waypoints"):
            raise ValueError(f"task must be 'hover' or 'waypoints', got {task!r}.")
        self.task = task
        self.start_offset = check_positive("start_offset", start_offset)
        self.hold_radius = check_positive("hold_radius", hold_radius)
        self.reach_radius = check_positive("reach_radius", reach_radius)
        self.n_waypoints = check_steps("n_waypoints", n_waypoints)
        self.task_metric_keys = (
            ("success", "mean_position_error")
            if task == "hover"
            else ("success", "waypoints_reached")
        )
        self._init_common((250 if task == "hover" else 750) if max_steps is None else max_steps,
                          render_mode)  # fmt: skip
        self.sim = QuadrotorSim()
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (18,), np.float32)
        self.waypoints = np.array([HOVER_TARGET])
        self.reached = 0
        self.errors: list[float] = []

    @property
    def target(self) -> np.ndarray:
        """The current target position (m)."""
        return self.waypoints[min(self.reached, len(self.waypoints) - 1)]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a hover from a perturbed state, or a waypoint course from rest.

        Raises:
            ValueError: For any option.
        """
        super().reset(seed=seed)
        if options:
            raise ValueError(f"Quadrotor tasks take no reset options, got {sorted(options)}.")
        rng = self.np_random
        home = np.array(HOVER_TARGET)
        if self.task == "hover":
            self.waypoints = home[None]
            tilt = rng.uniform(-0.09, 0.09, 3)
            quaternion = np.concatenate(([1.0], tilt))
            self.sim.reset(
                home + rng.uniform(-self.start_offset, self.start_offset, 3),
                rng.uniform(-0.3, 0.3, 3), quaternion / np.linalg.norm(quaternion),
                rng.uniform(-0.5, 0.5, 3),
            )  # fmt: skip
        else:
            self.waypoints = waypoint_course(self.n_waypoints, rng)[1:]
            self.sim.reset(home)
        self.reached, self.errors = 0, []
        self.steps, self._done = 0, False
        return self._observe(), {}

    def _observe(self) -> np.ndarray:
        sim = self.sim
        return np.concatenate(
            (self.target - sim.position, sim.velocity, sim.rotation().ravel(), sim.body_rates)
        ).astype(np.float32)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control step (0.02 s) of collective thrust and body rates.

        Raises:
            RuntimeError: Before the first reset or after the episode's end.
            ValueError: If the action is not four finite numbers.
        """
        self._require_running()
        command = self._check_action(action)
        before = float(np.linalg.norm(self.target - self.sim.position))
        self.sim.apply((command[0] + 1.0) * 0.5 * MAX_COLLECTIVE, command[1:] * MAX_RATE)
        self.steps += 1
        error = float(np.linalg.norm(self.target - self.sim.position))
        failed = left_flight(self.sim)
        if self.task == "hover":
            self.errors.append(error)
            reward = -error
            finished = False
        else:
            reward = before - error
            if error < self.reach_radius:
                self.reached += 1
                reward += 1.0
            finished = self.reached == len(self.waypoints)
        reward -= 10.0 if failed else 0.0
        terminated = failed or finished
        truncated = not terminated and self.steps >= self.max_steps
        info: dict[str, Any] = {"position_error": error}
        if terminated or truncated:
            self._done = True
            info[TASK_METRICS_KEY] = self._metrics(failed)
        return self._observe(), float(reward), terminated, truncated, info

    def _metrics(self, failed: bool) -> dict[str, float]:
        if self.task == "waypoints":
            return {
                "success": float(self.reached == len(self.waypoints)),
                "waypoints_reached": float(self.reached),
            }
        held = len(self.errors) >= HOLD_STEPS and max(self.errors[-HOLD_STEPS:]) < self.hold_radius
        return {
            "success": float(held and not failed),
            "mean_position_error": float(np.mean(self.errors)),
        }

    def expert_action(self) -> np.ndarray:
        """The privileged expert: the geometric controller on the true state, shape (4,).

        See :func:`~dagger_gym.envs.quadrotor.expert.hover_action`.
        """
        sim = self.sim
        return hover_action(self.target, sim.position, sim.velocity, sim.data.qpos[3:7])

    def _task_state(self) -> dict[str, Any]:
        return {"waypoints": self.waypoints, "reached": self.reached, "errors": self.errors}

    def _restore_task(self, state: dict[str, Any]) -> None:
        self.waypoints = np.asarray(state["waypoints"], dtype=float)
        self.reached = int(state["reached"])
        self.errors = list(state["errors"])

    def _draw(self) -> np.ndarray:
        distance = float(np.linalg.norm(self.target - self.sim.position))
        if self.task == "hover":
            status = [
                f"step {self.steps} / {self.max_steps}",
                f"off the hover point {distance:.2f} m",
            ]
        else:
            status = [
                f"step {self.steps} / {self.max_steps}",
                f"reached {self.reached} / {len(self.waypoints)}, next {distance:.2f} m away",
            ]
        return draw_hover(self.sim, self.waypoints, self.reached, status, self.task == "hover")
