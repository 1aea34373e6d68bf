"""The rover's frame with numpy: the map from above, its rocks, the start, the goal, the path."""

from __future__ import annotations

import itertools

import numpy as np

from dagger_gym.envs.rover.maps import ROCKS, TERRAINS, RoverMap
from dagger_gym.envs.text import draw_legend, draw_text

__all__ = ["CELL", "draw_map"]

CELL = 36
"""Pixels per cell side."""
TERRAIN_COLOURS = (
    (196, 164, 120),
    (236, 214, 150),
    (160, 160, 160),
    (110, 90, 80),
    (200, 230, 245),
)
ROCK_COLOURS = ((40, 40, 40), (230, 200, 40), (190, 80, 60))
PATH = (40, 60, 200)
GOAL = (40, 170, 60)
INK = (30, 30, 30)
LEGEND_ROWS = 70


def _centre(cell: int, width: int) -> tuple[int, int]:
    row, column = divmod(cell, width)
    return row * CELL + CELL // 2, column * CELL + CELL // 2


def _disc(
    image: np.ndarray, centre: tuple[int, int], radius: int, colour: tuple[int, int, int]
) -> None:
    rows, columns = np.ogrid[: image.shape[0], : image.shape[1]]
    inside = (rows - centre[0]) ** 2 + (columns - centre[1]) ** 2 <= radius**2
    image[inside] = colour


def _line(
    image: np.ndarray, a: tuple[int, int], b: tuple[int, int], colour: tuple[int, int, int]
) -> None:
    n = max(abs(b[0] - a[0]), abs(b[1] - a[1]), 1)
    for k in range(n + 1):
        r = round(a[0] + (b[0] - a[0]) * k / n)
        c = round(a[1] + (b[1] - a[1]) * k / n)
        image[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2] = colour


def draw_map(rover_map: RoverMap, path: list[int], t: int, horizon: int, cost: float) -> np.ndarray:
    """The frame (uint8 RGB) of a map and the path driven so far.

    Terrain colours, rocks as discs, S and G, the path in blue, and a legend with the step and
    the cost so far under the map.
    """
    height, width = rover_map.height * CELL, max(rover_map.width * CELL, 360)
    image = np.full((height + LEGEND_ROWS, width, 3), 250, dtype=np.uint8)
    for cell, terrain in enumerate(rover_map.terrain):
        row, column = divmod(cell, rover_map.width)
        block = image[row * CELL : (row + 1) * CELL, column * CELL : (column + 1) * CELL]
        block[:] = TERRAIN_COLOURS[terrain]
        block[-1, :] = block[:, -1] = 235  # the grid
        if rover_map.rocks[cell] >= 0:
            _disc(block, (CELL // 2, CELL // 2), CELL // 5, ROCK_COLOURS[rover_map.rocks[cell]])
    for a, b in itertools.pairwise(path):
        _line(image, _centre(a, rover_map.width), _centre(b, rover_map.width), PATH)
    if path:
        _disc(image, _centre(path[-1], rover_map.width), CELL // 4, PATH)
    for cell, label, colour in ((rover_map.start, "S", PATH), (rover_map.goal, "G", GOAL)):
        row, column = divmod(cell, rover_map.width)
        draw_text(image, label, row * CELL + 2, column * CELL + 2, colour, size=12,
                  background=(250, 250, 250))  # fmt: skip
    items = [(TERRAIN_COLOURS[k], name) for k, name in enumerate(TERRAINS)]
    items += [(ROCK_COLOURS[k], f"{name} rock") for k, name in enumerate(ROCKS)]
    bottom = draw_legend(image, items, height + 6, 6, INK, size=11)
    draw_text(image, f"step {t} / {horizon}, cost so far {cost:.2f}; blue: the path",
              max(bottom, height + 40) + 2, 6, INK, size=11)  # fmt: skip
    return image
