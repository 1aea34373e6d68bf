"""Frames of the point-cloud task: the scan in 3D, coloured by class, truth beside prediction.

Reference Figure 13's layout: the same view of a scene twice, the true classes on the left and
the labels so far on the right (grey: not labelled yet). The view is an oblique projection from
above the street's side; points are drawn far to near (painter's order) as 2x2 squares.
"""

from __future__ import annotations

import numpy as np

from dagger_gym.envs.pointcloud.scene import CLASSES
from dagger_gym.envs.text import draw_legend, draw_text

__all__ = ["COLOURS", "draw_labelled_scan"]

COLOURS = np.array(
    [
        (60, 160, 60),  # vegetation: green
        (230, 40, 200),  # wire: magenta
        (240, 160, 20),  # pole: orange
        (150, 120, 90),  # ground: brown
        (70, 120, 220),  # facade: blue
    ],
    dtype=np.uint8,
)
"""One colour per class, in :data:`~dagger_gym.envs.pointcloud.scene.CLASSES` order."""
UNLABELLED = np.array((200, 200, 200), np.uint8)
BACKGROUND = (250, 250, 250)
INK = (30, 30, 30)
PANEL = (300, 400)
"""Height and width of one panel, in pixels."""


def _rgb(colour: np.ndarray) -> tuple[int, int, int]:
    return int(colour[0]), int(colour[1]), int(colour[2])


def _project(points: np.ndarray, height: int, width: int) -> tuple[np.ndarray, ...]:
    """Pixel rows, columns and depth order of an oblique view (azimuth 15, elevation 35 deg)."""
    azimuth, elevation = np.radians(15.0), np.radians(35.0)
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    u = np.cos(azimuth) * x - np.sin(azimuth) * y
    depth = np.sin(azimuth) * x + np.cos(azimuth) * y
    v = np.cos(elevation) * z + np.sin(elevation) * depth
    span = max(np.ptp(u), np.ptp(v) * width / height, 1e-6)
    scale = (width - 20) / span
    cols = ((u - u.min()) * scale + 10).astype(np.int64)
    rows = (height - 10 - (v - v.min()) * scale).astype(np.int64)
    order = np.argsort(-depth, kind="stable")  # far first
    return rows, cols, order


def _panel(points: np.ndarray, labels: np.ndarray, title: str) -> np.ndarray:
    height, width = PANEL
    image = np.full((height, width, 3), BACKGROUND, np.uint8)
    if len(points):
        rows, cols, order = _project(points, height, width)
        colours = np.where(labels[:, None] >= 0, COLOURS[np.clip(labels, 0, None)], UNLABELLED)
        for dr in (0, 1):
            for dc in (0, 1):
                r, c = rows[order] + dr, cols[order] + dc
                inside = (r >= 0) & (r < height) & (c >= 0) & (c < width)
                image[r[inside], c[inside]] = colours[order][inside]
    draw_text(image, title, 4, 6, INK, size=13, background=BACKGROUND)
    return image


def draw_labelled_scan(
    points: np.ndarray, truth: np.ndarray, labels: np.ndarray, title: str
) -> np.ndarray:
    """The frame: truth (left) and labels (right, -1 unlabelled), a title and the legend.

    Args:
        points: ``(n, 3)`` points.
        truth: ``(n,)`` true classes.
        labels: ``(n,)`` labels so far (-1 for none yet).
        title: The line above the panels (scene, pass).

    Returns:
        An ``(H, W, 3)`` uint8 image.
    """
    truth = np.asarray(truth, dtype=np.int64)
    labels = np.asarray(labels, dtype=np.int64)
    done = labels >= 0
    accuracy = float(np.mean(labels[done] == truth[done])) if done.any() else float("nan")
    right = f"labels ({done.mean():.0%} labelled, accuracy {accuracy:.3f})"
    panels = np.concatenate(
        [
            _panel(points, truth, "ground truth"),
            np.full((PANEL[0], 6, 3), 255, np.uint8),
            _panel(points, labels, right if done.any() else "labels (none yet)"),
        ],
        axis=1,
    )
    header = np.full((24, panels.shape[1], 3), BACKGROUND, np.uint8)
    draw_text(header, title, 5, 6, INK, size=13)
    footer = np.full((26, panels.shape[1], 3), BACKGROUND, np.uint8)
    items = [(_rgb(COLOURS[k]), name) for k, name in enumerate(CLASSES)]
    items.append((_rgb(UNLABELLED), "not labelled yet"))
    draw_legend(footer, items, 6, 6, INK, size=12)
    return np.concatenate([header, panels, footer], axis=0)
