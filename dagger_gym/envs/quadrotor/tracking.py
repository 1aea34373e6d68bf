"""``DaggerGym/QuadrotorTracking-v0``: the waypoint course as a control task (reference §5.4).

The waypoints task (:mod:`~dagger_gym.envs.quadrotor.hover`) is reach-based: random points, a
reward for each one reached. Planners and system identification need a control task instead:
a time-indexed target ``target(t)``, a horizon, a quadratic cost (``cost_matrices()``,
``info["cost"]``) and a Markov observation. This is that view of the same drone and course: a
fixed course of ``n_waypoints`` points drawn from ``course_seed``, joined by minimum-jerk
segments of ``segment_time`` seconds, and flown once, noise-free from the exact start, by the
privileged expert (the geometric controller of Lee et al. 2010 with the path's velocity and
acceleration fed forward); the flown states and actions are the target, so it is an exact
trajectory of the simulator. Episodes start within ``start_offset`` of the start (the only
randomness: MuJoCo is deterministic).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from dagger_gym.envs.quadrotor.base import QuadrotorBase, check_positive, check_steps
from dagger_gym.envs.quadrotor.control import MAX_COLLECTIVE, MAX_RATE, attitude_command
from dagger_gym.envs.quadrotor.expert import POSITION_GAIN, VELOCITY_GAIN
from dagger_gym.envs.quadrotor.hover import left_flight, waypoint_course
from dagger_gym.envs.quadrotor.model import CONTROL_PERIOD
from dagger_gym.envs.quadrotor.render import draw_hover
from dagger_gym.envs.quadrotor.sim import QuadrotorSim
from dagger_gym.info_keys import TASK_METRICS_KEY

__all__ = ["FAILURE_STEP_COST", "SUCCESS_ERROR", "QuadrotorTrackingEnv"]

STATE_WEIGHTS = np.array([1.0] * 3 + [0.1] * 3 + [0.1] * 9 + [0.01] * 3)
"""The diagonal of Q on ``[position, velocity, rotation matrix, body rates]``."""
CONTROL_WEIGHTS = np.full(4, 0.1)
"""The diagonal of R on the action (collective and rates in [-1, 1])."""
FAILURE_STEP_COST = 10.0
"""What a failure (leaving the flight box, or flipping over) charges per step left."""
SUCCESS_ERROR = 0.1
"""An episode succeeds if it does not fail and stays this close to the path on average (m)."""
HOLD_TIME = 1.0
"""Seconds held at the last waypoint after the course."""


def _quaternion(rotation: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of the rotation nearest a 3 x 3 matrix."""
    u, _, vt = np.linalg.svd(rotation)
    r = u @ vt
    if np.linalg.det(r) < 0:
        r = u @ np.diag([1.0, 1.0, -1.0]) @ vt
    quaternion = np.empty(4)
    mujoco.mju_mat2Quat(quaternion, r.ravel())
    return quaternion


def _path(points: np.ndarray, segment_time: float, horizon: int) -> tuple[np.ndarray, ...]:
    """Minimum-jerk position, velocity and acceleration at each step (then held at the end)."""
    steps_per_segment = round(segment_time / CONTROL_PERIOD)
    t = np.arange(horizon + 1)
    segment = np.minimum(t // steps_per_segment, len(points) - 2)
    s = np.clip((t - segment * steps_per_segment) / steps_per_segment, 0.0, 1.0)
    start, delta = points[segment], points[segment + 1] - points[segment]
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    speed = (30 * s**2 - 60 * s**3 + 30 * s**4) / segment_time
    accel = (60 * s - 180 * s**2 + 120 * s**3) / segment_time**2
    done = t >= steps_per_segment * (len(points) - 1)
    speed[done], accel[done] = 0.0, 0.0
    return start + shape[:, None] * delta, speed[:, None] * delta, accel[:, None] * delta


class QuadrotorTrackingEnv(QuadrotorBase):
    """Track a time-indexed course through waypoints: the quadrotor as a control task.

    ## Description

    The MuJoCo quadrotor of the hover and waypoints tasks (0.8 kg, 500 Hz physics under a
    50 Hz control step), following the module docstring's target: ``target(t)`` is ``(x_ref[t],
    u_ref[t])``, ``horizon`` its length (``n_waypoints * segment_time`` plus 1 s of hold, in
    0.02 s steps: 450 by default). ``step_model(x, u)`` is the noise-free one-step map in
    observation coordinates, for planners (iLQR) and for checks.

    ## Action Space

    ``Box(-1, 1, (4,), float32)``: collective thrust and body rates, as the hover task's.

    ## Observation Space

    ``Box(-inf, inf, (18,), float64)``: the world position (m), the world velocity (m/s), the
    body-to-world rotation matrix (row-major, 9) and the body rates (rad/s): the Markov state.

    ## Rewards

    ``-cost``, ``info["cost"]`` at each step: ``(x_{t+1} - x_ref[t+1])' Q (...) + (u_t -
    u_ref[t])' R (...)`` (``cost_matrices()``: ``STATE_WEIGHTS``, ``CONTROL_WEIGHTS``); a
    failure charges ``FAILURE_STEP_COST`` for every step left, this one included.

    ## Starting State

    The course's start (1.5 m above the origin, level, at rest) moved by up to
    ``start_offset`` (0.05 m) on each axis.

    ## Episode End

    Terminated on a failure (leaving the box [-3.5, 3.5]^2 x [0.1, 4] m, or flipping over);
    truncated at the horizon. ``info["task_metrics"]``: ``success`` (1.0 if it did not fail
    and stayed within ``SUCCESS_ERROR``, 0.1 m, of the path on average), ``cost`` (the
    episode's total), ``failed`` and ``mean_position_error`` (m, to the target).

    ## Arguments

    ``n_waypoints`` (4), ``course_seed`` (0: the course; ``reset(seed=...)`` only moves the
    start), ``segment_time`` (2.0 s per waypoint), ``start_offset`` (0.05 m), ``render_mode``
    (``"rgb_array"``). ``expert_action()`` is the privileged geometric controller tracking the
    path.

    ## Version History

    - v0: Initial version.
    """

    task_metric_keys = ("success", "cost", "failed", "mean_position_error")

    def __init__(
        self,
        n_waypoints: int = 4,
        course_seed: int = 0,
        segment_time: float = 2.0,
        start_offset: float = 0.05,
        render_mode: str | None = None,
    ) -> None:
        """Create the env; see the class docstring's Arguments section."""
        self.n_waypoints = check_steps("n_waypoints", n_waypoints)
        if isinstance(course_seed, bool) or not isinstance(course_seed, int | np.integer):
            raise ValueError(f"course_seed must be an integer, got {course_seed!r}.")
        self.segment_time = check_positive("segment_time", segment_time)
        if self.segment_time < 0.5:
            raise ValueError(f"segment_time must be at least 0.5 s, got {segment_time!r}.")
        self.start_offset = float(start_offset)
        if not (np.isfinite(self.start_offset) and self.start_offset >= 0):
            raise ValueError(f"start_offset must be a number >= 0, got {start_offset!r}.")
        self.waypoints = waypoint_course(self.n_waypoints, np.random.default_rng(int(course_seed)))
        steps = round(self.segment_time / CONTROL_PERIOD) * self.n_waypoints
        self.horizon = steps + round(HOLD_TIME / CONTROL_PERIOD)
        self._init_common(self.horizon, render_mode)
        self.sim = QuadrotorSim()
        self._model_sim = QuadrotorSim()  # step_model's, so that planning never moves the drone
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (18,), np.float64)
        self._position, self._velocity, self._acceleration = _path(
            self.waypoints, self.segment_time, self.horizon
        )
        self.x_ref, self.u_ref = self._fly_reference()
        self.episode_cost = 0.0
        self.errors: list[float] = []

    # ------------------------------------------------------------------ the target
    def _tracking_action(self, sim: QuadrotorSim, t: int) -> np.ndarray:
        """The geometric controller toward the path at step t, with its feedforward."""
        t = min(t, self.horizon)
        error = self._position[t] - sim.position
        rate = self._velocity[t] - sim.velocity
        acceleration = self._acceleration[t] + POSITION_GAIN * error + VELOCITY_GAIN * rate
        thrust, rates = attitude_command(acceleration, sim.data.qpos[3:7])
        action = np.array((2.0 * thrust / MAX_COLLECTIVE - 1.0, *(r / MAX_RATE for r in rates)))
        return np.clip(action, -1.0, 1.0)

    def _fly_reference(self) -> tuple[np.ndarray, np.ndarray]:
        sim = QuadrotorSim()
        sim.reset(self.waypoints[0])
        states, actions = [self._state_of(sim)], []
        for t in range(self.horizon):
            action = self._tracking_action(sim, t)
            self._apply(sim, action)
            actions.append(action)
            states.append(self._state_of(sim))
        x_ref, u_ref = np.array(states), np.array(actions)
        x_ref.setflags(write=False)
        u_ref.setflags(write=False)
        return x_ref, u_ref

    @staticmethod
    def _state_of(sim: QuadrotorSim) -> np.ndarray:
        return np.concatenate(
            (sim.position, sim.velocity, sim.rotation().ravel(), sim.body_rates)
        ).astype(np.float64)

    @staticmethod
    def _apply(sim: QuadrotorSim, action: np.ndarray) -> None:
        sim.apply((action[0] + 1.0) * 0.5 * MAX_COLLECTIVE, action[1:] * MAX_RATE)

    def target(self, t: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(x_ref[t], u_ref[t])``: the target at step ``t`` (default: the current one).

        At the horizon the action is the last one.
        """
        t = self.steps if t is None else int(t)
        if not 0 <= t <= self.horizon:
            raise ValueError(f"target(t) takes a step 0 <= t <= {self.horizon}, got {t!r}.")
        return self.x_ref[t].copy(), self.u_ref[min(t, self.horizon - 1)].copy()

    def cost_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Q, R)`` of the step cost, in the observation's coordinates."""
        return np.diag(STATE_WEIGHTS), np.diag(CONTROL_WEIGHTS)

    def step_model(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The noise-free one-step map ``(N, 18), (N, 4) -> (N, 18)``, for planners.

        A rotation off SO(3) (a finite difference's) is replaced by the nearest one; the map
        runs on a simulator of its own, so planning never moves the drone.
        """
        states = np.atleast_2d(np.asarray(states, dtype=np.float64))
        actions = np.clip(np.atleast_2d(np.asarray(actions, dtype=np.float64)), -1.0, 1.0)
        sim, out = self._model_sim, np.empty_like(states)
        for i, (x, u) in enumerate(zip(states, actions, strict=True)):
            sim.reset(x[:3], x[3:6], _quaternion(x[6:15].reshape(3, 3)), x[15:18])
            self._apply(sim, u)
            out[i] = self._state_of(sim)
        return out

    # ------------------------------------------------------------------ the episode
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at the course's start, moved by up to ``start_offset`` per axis.

        Raises:
            ValueError: For any option.
        """
        super().reset(seed=seed)
        if options:
            raise ValueError(f"The tracking task takes no reset options, got {sorted(options)}.")
        offset = self.np_random.uniform(-self.start_offset, self.start_offset, 3)
        self.sim.reset(self.waypoints[0] + offset)
        self.steps, self._done, self.episode_cost, self.errors = 0, False, 0.0, []
        return self._state_of(self.sim), {}

    def _observe(self) -> np.ndarray:
        return self._state_of(self.sim)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control step (0.02 s) of collective thrust and body rates.

        Raises:
            RuntimeError: Before the first reset or after the episode's end.
            ValueError: If the action is not four finite numbers.
        """
        self._require_running()
        command = self._check_action(action)
        self._apply(self.sim, command)
        t = self.steps = self.steps + 1
        obs = self._state_of(self.sim)
        failed = left_flight(self.sim)
        dx, du = obs - self.x_ref[t], command - self.u_ref[t - 1]
        cost = float(dx @ (STATE_WEIGHTS * dx) + du @ (CONTROL_WEIGHTS * du))
        if failed:
            cost = FAILURE_STEP_COST * (self.horizon - t + 1)
        self.episode_cost += cost
        self.errors.append(float(np.linalg.norm(dx[:3])))
        truncated = not failed and t >= self.horizon
        info: dict[str, Any] = {"cost": cost}
        if failed or truncated:
            self._done = True
            mean_error = float(np.mean(self.errors))
            info[TASK_METRICS_KEY] = {
                "success": float(not failed and mean_error < SUCCESS_ERROR),
                "cost": self.episode_cost,
                "failed": bool(failed),
                "mean_position_error": mean_error,
            }
        return obs, -cost, failed, truncated, info

    def expert_action(self) -> np.ndarray:
        """The privileged expert: the geometric controller tracking the path, shape (4,)."""
        return self._tracking_action(self.sim, self.steps).astype(np.float32)

    def _task_state(self) -> dict[str, Any]:
        return {"episode_cost": self.episode_cost, "errors": self.errors}

    def _restore_task(self, state: dict[str, Any]) -> None:
        self.episode_cost = float(state["episode_cost"])
        self.errors = list(state["errors"])

    def _draw(self) -> np.ndarray:
        t = min(self.steps, self.horizon)
        error = float(np.linalg.norm(self.x_ref[t, :3] - self.sim.position))
        reached = int(min(t // round(self.segment_time / CONTROL_PERIOD), self.n_waypoints))
        status = [f"step {self.steps} / {self.horizon}", f"off the path {error:.2f} m"]
        return draw_hover(self.sim, self.waypoints[1:], reached, status, False)
