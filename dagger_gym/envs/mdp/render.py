"""Drawing of the finite MDPs' cells with numpy (``render_mode="rgb_array"``), words by Pillow.

The cells are laid out as the MDP's ``layout`` says (a row for RiverSwim, the grid for
GridWorld), each numbered with its state and named where it matters ("start", "goal", "bank");
the current one is dark, terminal ones green. A legend and the MDP's rules in a line or two run
under the cells.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from dagger_gym.envs.text import draw_legend, draw_text, text_size

__all__ = ["CELL_PIXELS", "CURRENT", "TERMINAL", "draw_cells"]

CELL_PIXELS = 64
"""Pixels per cell side."""
MIN_WIDTH = 256
"""The narrowest frame (a legend and notes need the room)."""
CURRENT = (40, 60, 160)
TERMINAL = (120, 200, 120)
CELL = (235, 235, 235)
BACKGROUND = (250, 250, 250)
BORDER = 150
TEXT = (40, 40, 40)
NUMBER = (120, 120, 120)
ON_CURRENT = (250, 250, 250)


def draw_cells(
    layout: tuple[int, int],
    terminal: np.ndarray,
    state: int | None,
    cell_pixels: int = CELL_PIXELS,
    labels: Mapping[int, str] | None = None,
    legend: Sequence[tuple[tuple[int, int, int], str]] = (),
    notes: Sequence[str] = (),
) -> np.ndarray:
    """The cells as an RGB image: the current one dark, terminal ones green; a legend under them.

    Args:
        layout: (rows, columns); state ``r * columns + c`` is drawn at (r, c), from the image's
            top-left corner.
        terminal: Which states are terminal, bool of shape (S,).
        state: The current state, or None before the first reset.
        cell_pixels: Pixels per cell side.
        labels: Words written in some cells (state: word).
        legend: (colour, meaning) pairs, under the cells.
        notes: Lines under the legend (the MDP's rules).

    Returns:
        uint8 of shape (rows * cell_pixels + the legend's height, max(columns * cell_pixels,
        256), 3).
    """
    rows, columns = layout
    n_states = terminal.shape[0]
    colours = np.full((n_states, 3), CELL, dtype=np.uint8)
    colours[terminal] = TERMINAL
    if state is not None:
        colours[state] = CURRENT
    grid = np.full((rows * columns, 3), BACKGROUND, dtype=np.uint8)
    grid[:n_states] = colours
    cells = grid.reshape(rows, columns, 3).repeat(cell_pixels, 0).repeat(cell_pixels, 1)
    cells[::cell_pixels] = cells[:, ::cell_pixels] = BORDER  # cell borders
    cells[-1] = cells[:, -1] = BORDER
    _write_cells(cells, columns, n_states, state, cell_pixels, labels or {})
    width = max(cells.shape[1], MIN_WIDTH)
    line = text_size("Ag", 12)[0] + 2
    footer = np.full((8 + line * (_legend_lines(legend, width) + len(notes)) + 4, width, 3),
                     BACKGROUND, dtype=np.uint8)  # fmt: skip
    row = draw_legend(footer, list(legend), 6, 6, TEXT, 12) if legend else 6
    for note in notes:
        draw_text(footer, note, row, 6, TEXT, 12)
        row += line
    top = np.full((cells.shape[0], width, 3), BACKGROUND, dtype=np.uint8)
    top[:, : cells.shape[1]] = cells
    return np.concatenate((top, footer), axis=0)


def _write_cells(
    cells: np.ndarray,
    columns: int,
    n_states: int,
    state: int | None,
    cell_pixels: int,
    labels: Mapping[int, str],
) -> None:
    """Each cell's state number in its corner, and its label (if any) along its bottom."""
    size = max(9, cell_pixels // 6)
    label_size = max(10, cell_pixels // 5)
    for s in range(n_states):
        top, left = (s // columns) * cell_pixels, (s % columns) * cell_pixels
        current = s == state
        draw_text(cells, str(s), top + 3, left + 5, ON_CURRENT if current else NUMBER, size)
        if s in labels:
            row = top + cell_pixels - text_size(labels[s], label_size)[0] - 3
            colour = ON_CURRENT if current else TEXT
            draw_text(cells, labels[s], row, left + cell_pixels // 2, colour, label_size, "center")


def _legend_lines(legend: Sequence[tuple[tuple[int, int, int], str]], width: int) -> int:
    """How many lines the legend takes in a frame ``width`` wide."""
    if not legend:
        return 0
    probe = np.zeros((200, width, 3), dtype=np.uint8)
    return draw_legend(probe, list(legend), 0, 6, TEXT, 12) // (text_size("Ag", 12)[0] + 2)
