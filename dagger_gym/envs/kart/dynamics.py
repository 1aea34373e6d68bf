"""Kart kinematics and the projection of a kart onto the centre line, batched over N karts.

Poses are arrays of shape (N,): positions as complex numbers ``x + 1j y`` (metres), headings in
radians. Every function is elementwise over karts (no reduction across them), so one kart
stepped alone gives bit-for-bit the numbers it gets inside a batch; the single env and the
batched env share these functions for that reason. Nothing here knows about rewards or learning.
"""

from __future__ import annotations

import numpy as np

from dagger_gym.envs.kart.track import Track

__all__ = ["SEARCH_WINDOW", "advance", "lateral_offset", "nearest_sample"]

SEARCH_WINDOW = 8
"""Samples searched on each side of a kart's previous nearest sample (4 m at 0.5 m spacing)."""
_WINDOW = np.arange(-SEARCH_WINDOW, SEARCH_WINDOW + 1)


def advance(
    positions: np.ndarray, headings: np.ndarray, steering: np.ndarray, step: float, turn: float
) -> tuple[np.ndarray, np.ndarray]:
    """One control period of a kart at fixed speed (a unicycle with bounded curvature).

    The heading turns by ``turn * steering`` over the period and the kart moves ``step`` metres
    along the mean heading (the midpoint rule: exact for the straight part, second order in a
    bend).

    Args:
        positions: Complex positions, shape (N,).
        headings: Headings (radians), shape (N,).
        steering: Executed steering in [-1, 1] (positive turns left), shape (N,).
        step: Metres travelled per period (speed times period).
        turn: Heading change (radians) at full lock over a period (``step / min_turn_radius``).

    Returns:
        The new positions and headings.
    """
    change = steering * turn
    positions = positions + step * np.exp(1j * (headings + 0.5 * change))
    return positions, headings + change


def nearest_sample(track: Track, positions: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """The index of each kart's nearest centre-line sample, searched near the previous one.

    A kart moves a couple of samples per period, so a window of ``2 * SEARCH_WINDOW + 1`` samples
    around its last nearest sample holds the new one; this is what makes the projection cheap.

    Args:
        track: The track.
        positions: Complex positions, shape (N,).
        previous: The previous nearest indices, shape (N,).

    Returns:
        The new nearest indices (in ``0 .. n_samples - 1``), shape (N,).
    """
    candidates = (previous[:, None] + _WINDOW) % track.points.shape[0]
    distances = np.abs(track.points[candidates] - positions[:, None])
    return candidates[np.arange(candidates.shape[0]), distances.argmin(axis=1)]


def lateral_offset(track: Track, positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Signed distance of each kart from the centre line (metres, positive to the left)."""
    return ((positions - track.points[indices]) * np.conj(track.tangents[indices])).imag
