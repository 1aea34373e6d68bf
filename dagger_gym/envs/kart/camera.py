"""The kart's egocentric camera: a small perspective image of the road ahead, by table lookup.

A pinhole camera rides on the kart, ``CAMERA_HEIGHT`` metres up, pitched down by
``CAMERA_PITCH`` and looking along the kart's heading. Each image pixel's ray meets the flat
ground at a fixed point of the kart's frame, so those points are computed once; a frame is then
the track raster read at the points rotated and moved to the kart's pose: a handful of
vectorised numpy operations over ``width * height`` points per kart, with nearest-pixel
sampling of the 0.25 m raster. That is what makes the image observation cost microseconds.
"""

from __future__ import annotations

import functools

import numpy as np

from dagger_gym.envs.kart.track import Track

__all__ = ["CAMERA_HEIGHT", "CAMERA_PITCH", "HORIZONTAL_FOV", "Camera"]

CAMERA_HEIGHT = 3.5
"""Metres above the ground."""
CAMERA_PITCH = np.radians(35.0)
"""Downward tilt of the optical axis (radians)."""
HORIZONTAL_FOV = np.radians(70.0)
"""Horizontal field of view (radians); the vertical one follows from the image's aspect."""


def ground_points(width: int, height: int) -> np.ndarray:
    """Where each pixel's ray meets the ground, in the kart's frame (complex: forward + 1j left).

    Args:
        width: Image columns.
        height: Image rows (row 0 is the top of the image, the farthest ground).

    Returns:
        Complex points, shape (height, width).

    Raises:
        ValueError: If the top row would look above the horizon (too tall an image).
    """
    focal = (width / 2.0) / np.tan(HORIZONTAL_FOV / 2.0)
    right = np.arange(width) + 0.5 - width / 2.0
    down = np.arange(height) + 0.5 - height / 2.0
    down_grid, right_grid = np.meshgrid(down / focal, right / focal, indexing="ij")
    sink = np.sin(CAMERA_PITCH) + np.cos(CAMERA_PITCH) * down_grid
    if sink.min() <= 0.05:
        raise ValueError(
            f"An image of {width}x{height} (width x height) would look above the horizon; use "
            "a height of at most about 0.8 times the width."
        )
    distance = CAMERA_HEIGHT / sink
    forward = distance * (np.cos(CAMERA_PITCH) - np.sin(CAMERA_PITCH) * down_grid)
    return forward - 1j * distance * right_grid


class Camera:
    """Renders the egocentric images of N karts at once.

    Args:
        track: The track whose raster is read.
        width: Image columns (25 in the reference).
        height: Image rows (19 in the reference).
        grayscale: One luminance channel instead of RGB.
        n_karts: How many karts it will render at once (chooses the faster lookup table).
    """

    def __init__(
        self, track: Track, width: int, height: int, grayscale: bool = False, n_karts: int = 1
    ) -> None:
        self.width, self.height = int(width), int(height)
        self.channels = 1 if grayscale else 3
        self.grayscale = bool(grayscale)
        self.points = ground_points(self.width, self.height)
        """The image's ground points in the kart's frame, shape (height, width)."""
        # In raster pixel units, with the 0.5 that turns truncation into rounding folded in;
        # single precision halves the memory traffic and is exact to 1e-3 pixel on the raster.
        self._grid = (self.points / track.resolution).ravel().astype(np.complex64)
        self._offset = complex(0.5, 0.5) - track.origin / track.resolution
        self._inverse_resolution = 1.0 / track.resolution
        self._raster_width = np.int32(track.raster.shape[1])
        # Rows of 3 bytes gather fastest for a few karts, packed 4-byte pixels for many.
        self._packed = not grayscale and n_karts > 8 and _overlapping_copy_works()
        if grayscale:
            self._table = track.gray_raster.ravel()
        else:
            self._table = track.raster.ravel() if self._packed else track.rgb_table

    def world_points(self, positions: np.ndarray, headings: np.ndarray) -> np.ndarray:
        """The ground points of every kart's image in world coordinates, shape (N, H * W)."""
        rotation = np.exp(1j * headings)
        return positions[:, None] + rotation[:, None] * self.points.ravel()

    def images(self, positions: np.ndarray, headings: np.ndarray) -> np.ndarray:
        """The karts' images, uint8, shape (N, height, width, channels).

        Args:
            positions: Complex positions, shape (N,).
            headings: Headings (radians), shape (N,).
        """
        n = positions.shape[0]
        centre = (positions * self._inverse_resolution + self._offset).astype(np.complex64)
        rotation = np.exp(1j * headings).astype(np.complex64)
        pixels = centre[:, None] + rotation[:, None] * self._grid
        flat = pixels.imag.astype(np.int32) * self._raster_width + pixels.real.astype(np.int32)
        values = self._table.take(flat, axis=0, mode="clip")
        if not self._packed:
            return values.reshape(n, self.height, self.width, self.channels)
        return _unpack_rgb(values.ravel()).reshape(n, self.height, self.width, 3)


def _unpack_rgb(packed: np.ndarray) -> np.ndarray:
    """RGB bytes from pixels packed ``R | G << 8 | B << 16``, shape (M, 3).

    Copying ``[..., :3]`` of the bytes is a strided copy that costs 20 times the lookup itself;
    instead each 4-byte pixel is written 3 bytes after the previous one, in increasing order, so
    that its zero byte is overwritten by the next pixel's red (:func:`_overlapping_copy_works`
    checks, once, that this numpy copies in that order).
    """
    size = packed.size
    buffer = np.empty(3 * size + 1, dtype=np.uint8)
    np.ndarray((size,), dtype=np.uint32, buffer=buffer, strides=(3,))[...] = packed
    return buffer[: 3 * size].reshape(size, 3)


@functools.cache
def _overlapping_copy_works() -> bool:
    rgb = np.random.default_rng(0).integers(0, 256, (4099, 3), dtype=np.uint8)
    packed = rgb[:, 0].astype(np.uint32) | rgb[:, 1].astype(np.uint32) << 8
    packed |= rgb[:, 2].astype(np.uint32) << 16
    return bool(np.array_equal(_unpack_rgb(packed), rgb))
