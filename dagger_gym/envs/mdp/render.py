"""Drawing of the finite MDPs' cells with numpy alone (``render_mode="rgb_array"``)."""

from __future__ import annotations

import numpy as np

__all__ = ["CELL_PIXELS", "draw_cells"]

CELL_PIXELS = 24
"""Pixels per cell side."""


def draw_cells(
    layout: tuple[int, int],
    terminal: np.ndarray,
    state: int | None,
    cell_pixels: int = CELL_PIXELS,
) -> np.ndarray:
    """The cells as an RGB image: the current one dark, terminal ones green.

    Args:
        layout: (rows, columns); state ``r * columns + c`` is drawn at (r, c).
        terminal: Which states are terminal, bool of shape (S,).
        state: The current state, or None before the first reset.
        cell_pixels: Pixels per cell side.

    Returns:
        uint8 of shape (rows * cell_pixels, columns * cell_pixels, 3).
    """
    rows, columns = layout
    n_states = terminal.shape[0]
    colours = np.full((n_states, 3), 235, dtype=np.uint8)
    colours[terminal] = (120, 200, 120)
    if state is not None:
        colours[state] = (40, 60, 160)
    grid = np.full((rows * columns, 3), 255, dtype=np.uint8)
    grid[:n_states] = colours
    image = grid.reshape(rows, columns, 3).repeat(cell_pixels, 0).repeat(cell_pixels, 1)
    image[::cell_pixels] = image[:, ::cell_pixels] = 150  # cell borders
    return image
