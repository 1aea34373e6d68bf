"""The kart's privileged expert: pure pursuit on the centre line from the true pose, batched.

Nothing here knows about learning: the expert reads the karts' poses and the track, as a
driver who sees the road would, and returns steering commands (the env turns them into labels,
:class:`~dagger_gym.envs.kart.steering.SteeringActions`).
"""

from __future__ import annotations

import numpy as np

from dagger_gym.envs.kart.track import Track

__all__ = ["pure_pursuit"]


def pure_pursuit(
    track: Track,
    positions: np.ndarray,
    headings: np.ndarray,
    indices: np.ndarray,
    lookahead_samples: int,
    min_turn_radius: float,
) -> np.ndarray:
    """Pure pursuit on the centre line: steering, shape (N,).

    The target is the centre-line point ``lookahead_samples`` samples ahead of the kart's
    nearest sample; the arc through it tangent to the heading has curvature ``2 y / d^2``
    (``y`` the target's lateral offset in the kart's frame, ``d`` its distance), and the
    command is that curvature times the minimum turn radius, clipped to [-1, 1].

    Args:
        track: The track.
        positions: Complex positions, shape (N,).
        headings: Headings (radians), shape (N,).
        indices: Each kart's nearest centre-line sample, shape (N,).
        lookahead_samples: How far ahead the target is, in centre-line samples.
        min_turn_radius: The kart's turn radius at full lock (metres).

    Returns:
        The steering commands in [-1, 1], float64.
    """
    target = track.points[(indices + lookahead_samples) % track.n_samples]
    local = (target - positions) * np.exp(-1j * headings)
    curvature = 2.0 * local.imag / np.maximum(np.abs(local) ** 2, 1e-9)
    return np.minimum(np.maximum(curvature * min_turn_radius, -1.0), 1.0)
