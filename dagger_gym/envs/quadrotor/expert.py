"""The privileged experts of the quadrotor tasks.

Hover and waypoints: a geometric controller (Lee, Leok & McClamroch, CDC 2010) on the true
state, toward the current target (:func:`hover_action`). The forest: the lattice planner that
sees the trees (:class:`~dagger_gym.envs.quadrotor.planner.ForestPlanner`, beside the forest's
map in :mod:`~dagger_gym.envs.quadrotor.planner`). Neither knows about learning.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dagger_gym.envs.quadrotor.control import MAX_COLLECTIVE, MAX_RATE, attitude_command

__all__ = ["MAX_POSITION_ERROR", "POSITION_GAIN", "VELOCITY_GAIN", "hover_action"]

POSITION_GAIN, VELOCITY_GAIN, MAX_POSITION_ERROR = 2.5, 2.5, 1.5
"""The hover expert's gains (1/s^2, 1/s) and the position error (m) it saturates at."""


def hover_action(
    target: np.ndarray, position: np.ndarray, velocity: np.ndarray, quaternion: Sequence[float]
) -> np.ndarray:
    """The geometric controller's action toward ``target``, in the action space's [-1, 1]^4.

    Args:
        target: The target position (m).
        position: The drone's world position (m).
        velocity: Its world velocity (m/s).
        quaternion: Its attitude (w, x, y, z).

    Returns:
        Collective thrust and body rates, float32 of shape (4,).
    """
    error = target - position
    distance = float(np.linalg.norm(error))
    if distance > MAX_POSITION_ERROR:  # limits the speed toward far waypoints
        error = error * (MAX_POSITION_ERROR / distance)
    acceleration = POSITION_GAIN * error - VELOCITY_GAIN * velocity
    thrust, rates = attitude_command(acceleration, quaternion)
    action = np.array((2.0 * thrust / MAX_COLLECTIVE - 1.0, *(r / MAX_RATE for r in rates)))
    return np.clip(action, -1.0, 1.0).astype(np.float32)
