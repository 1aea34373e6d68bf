"""The two tasks of reference §4.3 (Figures 18, 19): hover, and the nose-in funnel.

A task is a target: the states ``x_ref`` (``(horizon + 1, d)``, observation coordinates) and
actions ``u_ref`` (``(horizon, 4)``) to track, the heading frames in which the observation's
attitude is expressed, the quadratic cost's weights, and the failure bounds. Both targets are
exact trajectories of the noise-free simulator, ``x_ref[t + 1] = F(x_ref[t], u_ref[t])``, so the
expert linearised along them has no affine drift to fight and tracks them with zero cost without
noise.

- **Hover** at the origin, heading north: the trim. Not zero controls: the collective must carry
  the weight (``a3 = g cos(roll) cos(pitch) / 42.15`` near 0.2323) and the tail rotor's side
  thrust (-0.54 m/s^2 in body y) is balanced by a steady roll of ``asin(0.54 / 9.81)``
  (+3.155 degrees, right side down), held with zero rate controls (``a0 = a1 = a2 = 0``).
  With wind the roll and pitch change; :func:`~.model.flight_trim` solves for them.
- **Nose-in funnel**: circle the point (0, 0) anticlockwise seen from above, nose toward it,
  starting 4 m north of it, the radius widening by 0.4 m/s and climbing 0.4 m/s, one revolution
  in 15 s (speeds up to 4.2 m/s). The continuous-time trim along the circle (roll, pitch and
  collective from the force balance, rate controls from the wanted body rates) is the feedforward
  of a time-varying LQR that flies the noise-free simulator from the path's start; the flown
  trajectory and controls are the target, so it is feasible step by step.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from dagger_gym.control import tvlqr
from dagger_gym.envs.helicopter.dynamics import CONTROL_PERIOD, euler_quaternion, yaw_frame
from dagger_gym.envs.helicopter.model import (
    BODY_SIZE,
    decode,
    encode,
    flight_trim,
    linearize,
    rate_controls,
    transition,
)

__all__ = ["FAILURE_STEP_COST", "TASKS", "HelicopterTask", "make_task"]

MAX_POSITION_ERROR = 20.0
MAX_VELOCITY_ERROR = 5.0
MAX_RATE_ERROR = 2 * math.pi * 2
MAX_ATTITUDE_ERROR = math.radians(30.0)
"""The RL-competition simulator's failure bounds (m, m/s, rad/s, rad), on errors to the target."""
STATE_WEIGHTS = np.ones(BODY_SIZE)
CONTROL_WEIGHTS = np.ones(4)
FAILURE_STEP_COST = float(
    3 * MAX_POSITION_ERROR**2
    + 3 * MAX_VELOCITY_ERROR**2
    + 3 * MAX_RATE_ERROR**2
    + MAX_ATTITUDE_ERROR**2
)
"""The cost of a state at every bound (about 1749), charged per step left at a failure."""
TASKS = ("hover", "funnel")
DEFAULT_HORIZON = {"hover": 100, "funnel": 150}

FUNNEL_START_RADIUS = 4.0
FUNNEL_WIDENING = 0.4
FUNNEL_CLIMB = 0.4
FUNNEL_REVOLUTION_TIME = 15.0
"""Seconds per revolution of the funnel (``revolution_time``; shorter is faster)."""


@dataclass(frozen=True, eq=False)
class HelicopterTask:
    """A target to track, in observation coordinates (arrays read-only).

    Attributes:
        name: ``"hover"`` or ``"funnel"``.
        horizon: Steps per episode.
        delay: Control delay in steps (the observation holds the pending controls).
        wind: ``(north, east)`` m/s.
        x_ref: ``(horizon + 1, d)`` target observations.
        u_ref: ``(horizon, 4)`` target actions (with a delay: the control to send at t, applied
            at ``t + delay``).
        frames: ``(horizon + 1, 2)`` the heading frames (yaw quaternions' w, z) of each step.
        attitude_ref: ``(horizon + 1, 4)`` the target quaternions (for the attitude bound).
        start: ``(13,)`` the physical state at reset (``x_ref[0]``).
        start_pending: ``(delay, 4)`` the pending controls at reset.
        state_weights: ``(d,)`` the diagonal of Q (zero on the pending controls).
        control_weights: ``(4,)`` the diagonal of R.
    """

    name: str
    horizon: int
    delay: int
    wind: tuple[float, float]
    x_ref: np.ndarray
    u_ref: np.ndarray
    frames: np.ndarray
    attitude_ref: np.ndarray
    start: np.ndarray
    start_pending: np.ndarray
    state_weights: np.ndarray
    control_weights: np.ndarray

    @property
    def size(self) -> int:
        """The observation's length, ``12 + 4 delay``."""
        return BODY_SIZE + 4 * self.delay


def _hover_path(
    horizon: int, wind: tuple[float, float], revolution_time: float
) -> tuple[np.ndarray, ...]:
    del revolution_time  # hover stays put
    roll, pitch, collective = flight_trim(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1), wind)[0]
    physical = np.zeros((horizon + 1, 13))
    physical[:, 9:] = euler_quaternion(roll, pitch, 0.0)
    applied = np.tile([0.0, 0.0, 0.0, collective], (horizon, 1))
    return physical, applied, yaw_frame(np.zeros(horizon + 1))


def _funnel_geometry(
    times: np.ndarray, revolution_time: float = FUNNEL_REVOLUTION_TIME
) -> tuple[np.ndarray, ...]:
    """Position, velocity, acceleration ``(N, 3)`` and yaw ``(N,)`` of the funnel at ``times``."""
    w, g = 2 * math.pi / revolution_time, FUNNEL_WIDENING
    angle = w * times  # from north, anticlockwise seen from above
    radius = FUNNEL_START_RADIUS + FUNNEL_WIDENING * times
    cos, sin = np.cos(angle), np.sin(angle)
    # NED: north = r cos(angle), east = -r sin(angle) (anticlockwise seen from above), up = climb.
    position = np.stack([radius * cos, -radius * sin, -FUNNEL_CLIMB * times], axis=1)
    velocity = np.stack(
        [
            g * cos - radius * w * sin,
            -g * sin - radius * w * cos,
            np.full_like(times, -FUNNEL_CLIMB),
        ],
        axis=1,
    )
    acceleration = np.stack(
        [
            -2 * g * w * sin - radius * w * w * cos,
            -2 * g * w * cos + radius * w * w * sin,
            np.zeros_like(times),
        ],
        axis=1,
    )
    yaw = np.unwrap(np.arctan2(-position[:, 1], -position[:, 0]))  # the nose toward (0, 0)
    return position, velocity, acceleration, yaw


def _funnel_path(
    horizon: int, wind: tuple[float, float], revolution_time: float
) -> tuple[np.ndarray, ...]:
    times = np.arange(horizon + 1) * CONTROL_PERIOD
    position, velocity, acceleration, yaw = _funnel_geometry(times, revolution_time)
    roll, pitch, collective = flight_trim(velocity, acceleration, yaw, wind).T
    yaw_rate = np.gradient(yaw, CONTROL_PERIOD, edge_order=2)
    roll_rate = np.gradient(roll, CONTROL_PERIOD, edge_order=2)
    pitch_rate = np.gradient(pitch, CONTROL_PERIOD, edge_order=2)
    rates = np.stack(
        [
            roll_rate - yaw_rate * np.sin(pitch),
            pitch_rate * np.cos(roll) + yaw_rate * np.cos(pitch) * np.sin(roll),
            -pitch_rate * np.sin(roll) + yaw_rate * np.cos(pitch) * np.cos(roll),
        ],
        axis=1,
    )
    controls = rate_controls(rates, np.gradient(rates, CONTROL_PERIOD, axis=0, edge_order=2))
    physical = np.concatenate(
        [velocity, position, rates, euler_quaternion(roll, pitch, yaw)], axis=1
    )
    applied = np.concatenate([controls, collective[:, None]], axis=1)[:horizon]
    frames = yaw_frame(yaw)
    # Fly the path's trim with a tracking LQR in the noise-free simulator: the flown states and
    # controls are an exact trajectory, unlike the continuous-time trim sampled every 0.1 s.
    path = encode(physical, np.zeros((horizon + 1, 0, 4)), frames)
    A, B, c = linearize(path[:-1], applied, frames, 0, wind)
    Q, R = np.diag(STATE_WEIGHTS), np.diag(CONTROL_WEIGHTS)
    K, k, _, _ = tvlqr(A, B, Q, R, Qf=Q, c=c, x_ref=path, u_ref=applied)
    flown = np.empty_like(path)
    flown[0] = path[0]
    flown_controls = np.empty_like(applied)
    for t in range(horizon):
        flown_controls[t] = np.clip(k[t] - K[t] @ flown[t], -1.0, 1.0)
        flown[t + 1] = transition(
            flown[t : t + 1],
            flown_controls[t : t + 1],
            frames[t : t + 1],
            frames[t + 1 : t + 2],
            0,
            wind,
        )[0]
    return decode(flown, frames, 0)[0], flown_controls, frames


def _check_arguments(name: str, horizon: int | None, delay: int, wind: object) -> tuple:
    if name not in TASKS:
        raise ValueError(f"task must be 'hover' or 'funnel', got {name!r}.")
    if horizon is None:
        horizon = DEFAULT_HORIZON[name]
    if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
        raise ValueError(f"horizon must be a positive integer (steps of 0.1 s), got {horizon!r}.")
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
        raise ValueError(f"delay must be a non-negative integer (control steps), got {delay!r}.")
    try:
        pair = tuple(float(v) for v in wind)  # type: ignore[attr-defined]
    except TypeError:
        pair = ()
    if len(pair) != 2 or not all(math.isfinite(v) for v in pair):
        raise ValueError(f"wind is (north, east) in m/s, e.g. (0.0, 0.0); got {wind!r}.")
    return name, int(horizon), int(delay), pair


def make_task(
    name: str,
    horizon: int | None = None,
    delay: int = 0,
    wind: object = (0.0, 0.0),
    revolution_time: float = FUNNEL_REVOLUTION_TIME,
) -> HelicopterTask:
    """The task ``name`` (``"hover"``, ``"funnel"``), cached: envs built alike share it.

    ``revolution_time`` (s) sets the funnel's speed: 15 s a revolution by default, 10 s half as
    fast again (6.3 m/s at the end; below about 9 s no trim is within 0.5 rad of level flight).
    Hover ignores it.

    Raises:
        ValueError: For an unknown task, a bad horizon, delay, wind or revolution time.
    """
    if isinstance(revolution_time, bool) or not (
        isinstance(revolution_time, (int, float, np.number))
        and math.isfinite(revolution_time)
        and revolution_time > 0
    ):
        raise ValueError(
            f"revolution_time is the funnel's seconds per revolution, a positive number (the "
            f"default is {FUNNEL_REVOLUTION_TIME}); got {revolution_time!r}."
        )
    try:
        return _make_task(*_check_arguments(name, horizon, delay, wind), float(revolution_time))
    except ValueError as error:
        if "No trim" not in str(error):
            raise
        raise ValueError(
            f"the funnel at revolution_time={revolution_time} s (wind {wind}) has no trim "
            "within 0.5 rad of level flight: fly it slower (9 s or more without wind)."
        ) from None


@functools.lru_cache(maxsize=32)
def _make_task(
    name: str, horizon: int, delay: int, wind: tuple[float, float], revolution_time: float
) -> HelicopterTask:
    path = _hover_path if name == "hover" else _funnel_path
    physical, applied, frames = path(horizon, wind, revolution_time)
    # Controls after the horizon only fill the pending queue's targets: hold the last one.
    extended = np.concatenate([applied, np.repeat(applied[-1:], delay + 1, axis=0)])
    pending = np.stack([extended[t : t + delay] for t in range(horizon + 1)])
    x_ref = encode(physical, pending, frames)
    state_weights = np.concatenate([STATE_WEIGHTS, np.zeros(4 * delay)])
    arrays = {
        "x_ref": x_ref,
        "u_ref": extended[delay : delay + horizon],
        "frames": frames,
        "attitude_ref": physical[:, 9:13],
        "start": physical[0],
        "start_pending": pending[0],
        "state_weights": state_weights,
        "control_weights": CONTROL_WEIGHTS.copy(),
    }
    for array in arrays.values():
        array.setflags(write=False)
    return HelicopterTask(name=name, horizon=horizon, delay=delay, wind=wind, **arrays)
