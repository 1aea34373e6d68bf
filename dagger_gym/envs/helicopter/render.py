"""The helicopter's ``rgb_array`` frame, drawn with numpy (and Pillow for the words).

Two 240 x 240 panels side by side, each titled: seen from above (north up, east right) and seen
from the south (altitude up, east right), on one scale fitted to the task's target path, the
grid's spacing written under them. The background (titles, grid, target path, legend) is drawn
once per env; a frame adds the helicopter's trail, the target at this step, the helicopter, its
nose and (seen from the south) its rotor's tilt, and a bar of the episode's progress labelled
with the step.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dagger_gym.envs.helicopter.tasks import HelicopterTask
from dagger_gym.envs.text import draw_legend, draw_text

__all__ = ["FRAME_SHAPE", "PANEL", "PANEL_TOP", "HelicopterRenderer"]

PANEL = 240
PANEL_TOP = 20
"""Rows above the panels, for their titles; the panels are ``frame[PANEL_TOP:PANEL_TOP+PANEL]``."""
FOOTER = 48
"""Rows below the panels: the legend, and the progress bar with the step."""
FRAME_SHAPE = (PANEL_TOP + PANEL + FOOTER, 2 * PANEL, 3)
TEXT = (40, 40, 40)
BACKGROUND = (247, 247, 244)
GRID = (226, 226, 222)
BORDER = (150, 150, 150)
TARGET_PATH = (160, 170, 190)
TARGET_NOW = (40, 160, 60)
TRAIL = (240, 150, 40)
BODY = (210, 40, 40)
NOSE = (20, 20, 20)
PROGRESS = (90, 120, 200)


def _line_points(rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer pixels along the polyline through ``(rows, cols)`` (one per pixel of length)."""
    if len(rows) < 2:
        return np.round(rows).astype(int), np.round(cols).astype(int)
    counts = np.ceil(np.maximum(np.abs(np.diff(rows)), np.abs(np.diff(cols)))).astype(int) + 1
    segment = np.repeat(np.arange(len(rows) - 1), counts)
    offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    fraction = offsets / np.maximum(np.repeat(counts, counts) - 1, 1)
    row = rows[segment] + fraction * (rows[segment + 1] - rows[segment])
    col = cols[segment] + fraction * (cols[segment + 1] - cols[segment])
    return np.round(row).astype(int), np.round(col).astype(int)


def _draw_line(
    image: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    color: tuple[int, int, int],
    panel: int,
    width: int = 1,
) -> None:
    """Draw a polyline inside panel ``panel`` (0 left, 1 right); what leaves it is cut."""
    row, col = _line_points(np.asarray(rows, float), np.asarray(cols, float))
    for dr in range(width):
        for dc in range(width):
            r, c = row + dr, col + dc
            inside = (r >= 0) & (r < PANEL) & (c >= panel * PANEL) & (c < (panel + 1) * PANEL)
            image[r[inside], c[inside]] = color


def _draw_disc(
    image: np.ndarray,
    row: float,
    col: float,
    radius: float,
    color: tuple[int, int, int],
    panel: int,
    ring: bool = False,
) -> None:
    """Fill a disc (or draw a ring 2 pixels wide) of ``radius`` pixels inside ``panel``."""
    size = int(np.ceil(radius)) + 2
    r0, c0 = round(row), round(col)
    rows = np.arange(max(r0 - size, 0), min(r0 + size + 1, PANEL))
    cols = np.arange(max(c0 - size, panel * PANEL), min(c0 + size + 1, (panel + 1) * PANEL))
    if not len(rows) or not len(cols):
        return
    distance = np.hypot(rows[:, None] - row, cols[None, :] - col)
    mask = np.abs(distance - radius) <= 1.0 if ring else distance <= radius
    window = image[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
    window[mask] = color


class HelicopterRenderer:
    """Draws the frames of one env: the view fitted to ``task``'s target, the trail it records.

    Args:
        task: The task whose target path is drawn and whose extent sets the scale.
    """

    def __init__(self, task: HelicopterTask) -> None:
        self.task = task
        north, east, down = task.x_ref[:, 3], task.x_ref[:, 4], task.x_ref[:, 5]
        self._center = np.array(
            [(north.max() + north.min()) / 2, (east.max() + east.min()) / 2,
             -(down.max() + down.min()) / 2]
        )  # fmt: skip
        spans = np.array([np.ptp(north), np.ptp(east), np.ptp(down)])
        half = max(spans.max() / 2 + 2.5, 4.0)  # metres from the centre to a panel's edge
        self._scale = (PANEL / 2 - 8) / half  # pixels per metre
        self._trail: list[tuple[float, float, float]] = []
        self._spacing = 1.0 if half < 8 else 5.0
        self._background = self._draw_background(north, east, -down, self._spacing)

    def _top(self, north: np.ndarray, east: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel rows and columns of the left panel (north up, east right)."""
        rows = PANEL / 2 - (np.asarray(north) - self._center[0]) * self._scale
        return rows, PANEL / 2 + (np.asarray(east) - self._center[1]) * self._scale

    def _side(self, east: np.ndarray, altitude: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel rows and columns of the right panel (altitude up, east right)."""
        rows = PANEL / 2 - (np.asarray(altitude) - self._center[2]) * self._scale
        return rows, 1.5 * PANEL + (np.asarray(east) - self._center[1]) * self._scale

    def _grid_values(self, axis: int, spacing: float) -> np.ndarray:
        """Multiples of ``spacing`` (metres) along ``axis`` (north, east, altitude) in view."""
        half = PANEL / 2 / self._scale
        low = np.floor((self._center[axis] - half) / spacing)
        high = np.ceil((self._center[axis] + half) / spacing)
        return np.arange(low, high + 1) * spacing

    def _draw_background(
        self, north: np.ndarray, east: np.ndarray, altitude: np.ndarray, spacing: float
    ) -> np.ndarray:
        frame = np.empty(FRAME_SHAPE, dtype=np.uint8)
        frame[:] = BACKGROUND
        image = frame[PANEL_TOP : PANEL_TOP + PANEL]
        for panel, vertical_axis in enumerate((0, 2)):  # north, then altitude, up the panel
            for value in self._grid_values(1, spacing):  # east: columns of both panels
                col = (panel + 0.5) * PANEL + (value - self._center[1]) * self._scale
                _draw_line(image, [0, PANEL - 1], [col, col], GRID, panel)
            for value in self._grid_values(vertical_axis, spacing):
                row = PANEL / 2 - (value - self._center[vertical_axis]) * self._scale
                _draw_line(image, [row, row], [panel * PANEL, (panel + 1) * PANEL - 1], GRID, panel)
        _draw_line(image, *self._top(north, east), TARGET_PATH, 0, width=2)
        _draw_line(image, *self._side(east, altitude), TARGET_PATH, 1, width=2)
        image[:, PANEL - 1 : PANEL + 1] = BORDER
        image[[0, -1], :] = BORDER
        image[:, [0, -1]] = BORDER
        titles = ("From above: north up, east right", "From the south: altitude up, east right")
        for panel, title in enumerate(titles):
            draw_text(frame, title, 3, round((panel + 0.5) * PANEL), TEXT, 11, "center")
        legend = [
            (TARGET_PATH, "target path"),
            (TARGET_NOW, "target now"),
            (TRAIL, "flown path"),
            (BODY, "helicopter"),
            (NOSE, "nose, rotor"),
        ]
        draw_legend(frame, legend, PANEL_TOP + PANEL + 3, 6, TEXT, 11)
        grid = f"grid {spacing:g} m"
        draw_text(frame, grid, PANEL_TOP + PANEL + 3, 2 * PANEL - 6, TEXT, 11, "right")
        return frame

    def restart(self, state: Sequence[float]) -> None:
        """Forget the trail; it starts at ``state``'s position (a new episode or a restore)."""
        self._trail = [(state[3], state[4], state[5])]

    def record(self, state: Sequence[float]) -> None:
        """Add ``state``'s position to the trail (after each step)."""
        self._trail.append((state[3], state[4], state[5]))

    def frame(self, state: Sequence[float], t: int) -> np.ndarray:
        """The frame (:data:`FRAME_SHAPE`, uint8) at step ``t`` with the helicopter in ``state``."""
        frame = self._background.copy()
        image = frame[PANEL_TOP : PANEL_TOP + PANEL]
        target = self.task.x_ref[t]
        row, col = self._top(target[3], target[4])
        _draw_disc(image, row, col, 6, TARGET_NOW, 0, ring=True)
        row, col = self._side(target[4], -target[5])
        _draw_disc(image, row, col, 6, TARGET_NOW, 1, ring=True)
        trail = np.array(self._trail)
        _draw_line(image, *self._top(trail[:, 0], trail[:, 1]), TRAIL, 0, width=2)
        _draw_line(image, *self._side(trail[:, 1], -trail[:, 2]), TRAIL, 1, width=2)
        self._draw_helicopter(image, state)
        self._draw_progress(frame, t)
        return frame

    def _draw_progress(self, frame: np.ndarray, t: int) -> None:
        """The bar of the episode's progress, after its label ``step t / horizon``."""
        top = PANEL_TOP + PANEL + 27
        horizon = self.task.horizon
        label = f"step {t} / {horizon}"
        left = 6 + draw_text(frame, label, top - 2, 6, TEXT, 11) + 8
        right = 2 * PANEL - 6
        frame[top + 3 : top + 13, left:right] = BORDER
        frame[top + 4 : top + 12, left + 1 : right - 1] = BACKGROUND
        done = round((right - left - 2) * min(t / horizon, 1.0))
        frame[top + 4 : top + 12, left + 1 : left + 1 + done] = PROGRESS

    def _draw_helicopter(self, image: np.ndarray, state: Sequence[float]) -> None:
        north, east, down = state[3], state[4], state[5]
        qw, qx, qy, qz = state[9], state[10], state[11], state[12]
        # Body x (the nose) and body y (across the rotor) in the NED world, from the quaternion.
        nose = (1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + qw * qz), 2 * (qx * qz - qw * qy))
        side = (2 * (qx * qy - qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz + qw * qx))
        length = 14.0  # pixels
        row, col = self._top(north, east)
        _draw_line(image, [row, row - length * nose[0]], [col, col + length * nose[1]], NOSE, 0, 2)
        _draw_disc(image, row, col, 5, BODY, 0)
        # Seen from the south, down is down the image: a row grows with the down component.
        row, col = self._side(east, -down)
        rotor_row, rotor_col = length * side[2], length * side[1]
        _draw_line(
            image, [row - rotor_row, row + rotor_row], [col - rotor_col, col + rotor_col],
            NOSE, 1, 2,
        )  # fmt: skip
        _draw_line(image, [row, row + length * nose[2]], [col, col + length * nose[1]], NOSE, 1, 2)
        _draw_disc(image, row, col, 5, BODY, 1)
