"""Drawing of :class:`~dagger_gym.envs.platformer.PlatformerEnv` frames with numpy alone.

One pixel is one distance unit, so a tile is 16 x 16 pixels; the view is 24 tiles wide, the
player a third of the way across, and a bar along the top, labelled with its percentage, shows
the progress to the goal's flag (words by Pillow, :mod:`dagger_gym.envs.text`).
"""

from __future__ import annotations

import numpy as np

from dagger_gym.envs.platformer.physics import DEAD, PLAYER_H, PLAYER_W, State
from dagger_gym.envs.platformer.stage import (
    BLOCK,
    ENEMY_H,
    ENEMY_W,
    GROUND,
    N_ROWS,
    PIPE,
    PLATFORM,
    SUBUNITS,
    TILE_UNITS,
    Stage,
)
from dagger_gym.envs.text import draw_text

__all__ = ["VIEW_HEIGHT", "VIEW_WIDTH", "draw_view"]

VIEW_TILES = 24
VIEW_WIDTH = VIEW_TILES * TILE_UNITS
VIEW_HEIGHT = N_ROWS * TILE_UNITS

SKY = np.array([110, 150, 250], dtype=np.uint8)
TILE_COLOURS = {
    GROUND: np.array([160, 90, 40], dtype=np.uint8),
    BLOCK: np.array([200, 120, 60], dtype=np.uint8),
    PIPE: np.array([40, 170, 60], dtype=np.uint8),
    PLATFORM: np.array([230, 180, 70], dtype=np.uint8),
}
EDGE = np.array([60, 30, 10], dtype=np.uint8)
ENEMY = np.array([120, 60, 20], dtype=np.uint8)
PLAYER = np.array([220, 30, 30], dtype=np.uint8)
PLAYER_DEAD = np.array([90, 90, 90], dtype=np.uint8)
POLE = np.array([240, 240, 240], dtype=np.uint8)
FLAG = np.array([30, 200, 30], dtype=np.uint8)
BAR = np.array([250, 250, 80], dtype=np.uint8)
BAR_EDGE = np.array([30, 40, 90], dtype=np.uint8)
LABEL = (20, 30, 70)


def _box(frame: np.ndarray, left: int, bottom: int, width: int, height: int, colour: np.ndarray):
    """Fill a box given in world pixels from the frame's bottom, clipped to the frame."""
    top = VIEW_HEIGHT - bottom - height
    rows = slice(max(top, 0), max(min(top + height, VIEW_HEIGHT), 0))
    cols = slice(max(left, 0), max(min(left + width, VIEW_WIDTH), 0))
    frame[rows, cols] = colour


def _tiles(frame: np.ndarray, stage: Stage, camera: int) -> None:
    first = camera // TILE_UNITS
    for col in range(first, min(first + VIEW_TILES + 1, stage.n_cols)):
        left = col * TILE_UNITS - camera
        for row in range(N_ROWS):
            kind = int(stage.tiles[row, col])
            if kind:
                _box(frame, left, row * TILE_UNITS, TILE_UNITS, TILE_UNITS, EDGE)
                _box(frame, left + 1, row * TILE_UNITS + 1, 14, 14, TILE_COLOURS[kind])


def draw_view(stage: Stage, state: State | None) -> np.ndarray:
    """An RGB frame of ``stage`` around the player of ``state`` (the start if None).

    Returns:
        A (224, 384, 3) uint8 image.
    """
    frame = np.empty((VIEW_HEIGHT, VIEW_WIDTH, 3), dtype=np.uint8)
    frame[:] = SKY
    x, y, tick, alive, flags = (
        (2 * 256, 512, 0, -1, 0)
        if state is None
        else (
            state[0],
            state[1],
            state[4],
            state[5],
            state[6],
        )
    )
    px, py = x // SUBUNITS, y // SUBUNITS
    camera = max(px - VIEW_WIDTH // 3, 0)
    _tiles(frame, stage, camera)
    goal = stage.goal_x // SUBUNITS - camera
    _box(frame, goal + 6, 2 * TILE_UNITS, 4, 9 * TILE_UNITS, POLE)
    _box(frame, goal - 10, 9 * TILE_UNITS, 16, 10, FLAG)
    for i, enemy in enumerate(stage.enemies):
        if alive >> i & 1:
            ex, ey = enemy.x_at(tick) // SUBUNITS - camera, enemy.y // SUBUNITS
            _box(frame, ex, ey, ENEMY_W // SUBUNITS, ENEMY_H // SUBUNITS - 4, ENEMY)
            _box(frame, ex + 3, ey + 6, 3, 3, POLE)
            _box(frame, ex + ENEMY_W // SUBUNITS - 6, ey + 6, 3, 3, POLE)
    colour = PLAYER_DEAD if flags & DEAD else PLAYER
    _box(frame, px - camera, py, PLAYER_W // SUBUNITS, PLAYER_H // SUBUNITS, colour)
    _box(frame, px - camera + 7, py + 10, 3, 3, POLE)
    _progress_bar(frame, max(px, 0) / max(stage.goal_x // SUBUNITS, 1))
    return frame


def _progress_bar(frame: np.ndarray, fraction: float) -> None:
    """The progress to the flag along the top: ``to the flag 37%``, then the bar."""
    fraction = min(max(fraction, 0.0), 1.0)
    left = 6 + draw_text(frame, f"to the flag {100 * fraction:.0f}%", 2, 6, LABEL, 12) + 8
    right = VIEW_WIDTH - 6
    frame[5:15, left:right] = BAR_EDGE
    frame[6:14, left + 1 : right - 1] = SKY
    frame[6:14, left + 1 : left + 1 + round((right - left - 2) * fraction)] = BAR
