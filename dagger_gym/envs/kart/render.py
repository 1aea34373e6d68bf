"""Frames of :class:`~dagger_gym.envs.kart.KartEnv`: the track from above, and the kart's view.

A frame is the whole track from above (the raster, shrunk by averaging blocks, computed once per
renderer), with the ground the camera sees dotted in yellow and the kart as a blue disc with its
heading, beside the egocentric image enlarged 8 times; under it, the episode's falls (counted,
and one red tick per fall), the lap covered and a legend, each labelled (words by Pillow,
:mod:`dagger_gym.envs.text`). ``"human"`` mode shows the same frame in a pygame window.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.envs.kart.camera import Camera
from dagger_gym.envs.kart.track import Track
from dagger_gym.envs.text import draw_legend, draw_text

__all__ = ["KartRenderer"]

OVERVIEW_SIZE = 400
"""Pixels of the overview's longer side (about)."""
VIEW_SCALE = 8
PAD = 8
BACKGROUND = np.array([25, 25, 30], dtype=np.uint8)
KART = np.array([40, 90, 255], dtype=np.uint8)
FOOTPRINT = np.array([255, 220, 0], dtype=np.uint8)
FALL = np.array([230, 50, 50], dtype=np.uint8)
TEXT = (225, 225, 225)
TITLE = 18
"""Rows above the camera image, for its title."""


class KartRenderer:
    """Draws frames of one track; holds the window in ``"human"`` mode.

    Args:
        track: The track.
        camera: The karts' camera (its ground points are drawn).
    """

    def __init__(self, track: Track, camera: Camera) -> None:
        self.track, self.camera = track, camera
        rgb = track.rgb_raster()
        self.block = max(1, int(np.ceil(max(rgb.shape[:2]) / OVERVIEW_SIZE)))
        h, w = (rgb.shape[0] // self.block) * self.block, (rgb.shape[1] // self.block) * self.block
        blocks = rgb[:h, :w].reshape(h // self.block, self.block, w // self.block, self.block, 3)
        # Row 0 of the raster is the smallest y; flip so that north is up.
        self.overview = blocks.mean(axis=(1, 3)).astype(np.uint8)[::-1].copy()
        self._scale = 1.0 / (track.resolution * self.block)
        self._window: Any = None
        self._clock: Any = None

    def _to_overview(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        local = (points - self.track.origin) * self._scale
        rows = self.overview.shape[0] - 1 - local.imag.astype(np.intp)
        cols = local.real.astype(np.intp)
        keep = (rows >= 0) & (rows < self.overview.shape[0]) & (cols >= 0)
        keep &= cols < self.overview.shape[1]
        return rows[keep], cols[keep]

    def frame(
        self,
        position: complex,
        heading: float,
        image: np.ndarray,
        falls: int,
        lap_fraction: float | None = None,
    ) -> np.ndarray:
        """One RGB frame, uint8, shape (max(overview height, view height + 150), ...).

        Args:
            position: The kart's position (complex, metres).
            heading: Its heading (radians).
            image: Its egocentric image, (H, W, C) uint8.
            falls: Falls so far in the episode (written, and drawn as ticks).
            lap_fraction: The part of the lap covered, if known (written as a percentage).
        """
        top = self.overview.copy()
        footprint = self.camera.world_points(np.array([position]), np.array([heading]))[0]
        rows, cols = self._to_overview(footprint)
        top[rows, cols] = FOOTPRINT
        ahead = position + np.exp(1j * heading) * np.linspace(0.0, 12.0, 13)
        rows, cols = self._to_overview(ahead)
        top[rows, cols] = KART
        yy, xx = np.mgrid[-3:4, -3:4]
        disc = (yy**2 + xx**2 <= 9).ravel()
        rows, cols = self._to_overview(
            position + (xx.ravel() + 1j * yy.ravel())[disc] / self._scale
        )
        top[rows, cols] = KART

        view = np.repeat(np.repeat(image, VIEW_SCALE, axis=0), VIEW_SCALE, axis=1)
        if view.shape[2] == 1:
            view = np.repeat(view, 3, axis=2)
        width = max(view.shape[1], 200)
        height = max(top.shape[0], TITLE + view.shape[0] + 150)
        frame = np.empty((height, top.shape[1] + width + 2 * PAD, 3), dtype=np.uint8)
        frame[:] = BACKGROUND
        frame[: top.shape[0], : top.shape[1]] = top
        draw_text(frame, "Track from above", 4, 6, TEXT, 12, background=tuple(BACKGROUND))
        left = top.shape[1] + PAD
        draw_text(frame, "Camera: what the policy sees", PAD - 4, left, TEXT, 12)
        frame[TITLE + PAD : TITLE + PAD + view.shape[0], left : left + view.shape[1]] = view
        row = TITLE + 2 * PAD + view.shape[0]
        size = f"{image.shape[1]} x {image.shape[0]} pixels, shown {VIEW_SCALE}x"
        draw_text(frame, size, row - 6, left, TEXT, 11)
        self._write_status(frame, row + 14, left, width, falls, lap_fraction)
        return frame

    def _write_status(
        self,
        frame: np.ndarray,
        row: int,
        left: int,
        width: int,
        falls: int,
        lap_fraction: float | None,
    ) -> None:
        """The falls (a count and a tick each), the lap covered and the legend."""
        draw_text(frame, f"Falls this episode: {falls}", row, left, TEXT, 12)
        row += 18
        for fall in range(min(falls, width // 6)):
            frame[row : row + PAD, left + 6 * fall : left + 6 * fall + 4] = FALL
        row += PAD + 6
        if lap_fraction is not None:
            draw_text(frame, f"Lap covered: {100 * lap_fraction:.0f}%", row, left, TEXT, 12)
            row += 20
        legend = [(tuple(KART), "kart, heading"), (tuple(FOOTPRINT), "camera's ground")]
        draw_legend(frame, legend, row, left, TEXT, 11, right=left + width)

    def show(self, frame: np.ndarray, fps: float) -> None:
        """Show ``frame`` in the pygame window (opened on first use), at most ``fps`` per second.

        Raises:
            gymnasium.error.DependencyNotInstalled: Without pygame.
        """
        try:
            import pygame
        except ImportError as error:
            from gymnasium.error import DependencyNotInstalled

            raise DependencyNotInstalled(
                'render_mode="human" needs pygame: pip install pygame (or "dagger-gym[human]").'
            ) from error
        if self._window is None:
            pygame.init()
            pygame.display.init()
            pygame.display.set_caption("DaggerGym/Kart-v0")
            self._window = pygame.display.set_mode((frame.shape[1], frame.shape[0]))
            self._clock = pygame.time.Clock()
        surface = pygame.surfarray.make_surface(np.ascontiguousarray(frame.transpose(1, 0, 2)))
        self._window.blit(surface, (0, 0))
        pygame.event.pump()
        pygame.display.flip()
        self._clock.tick(fps)

    def close(self) -> None:
        """Close the window, if one is open."""
        if self._window is not None:
            import pygame

            pygame.display.quit()
            pygame.quit()
            self._window = None
