"""Top-down numpy drawings of the quadrotor tasks (``render_mode="rgb_array"``).

MuJoCo's offscreen renderer needs an OpenGL context (EGL or OSMesa); where neither works, as on
headless machines without GPU drivers, ``mujoco.Renderer`` fails, so the frames are drawn with
numpy from the simulator's state instead: the same picture on every machine, and no GL needed
(the words are written with Pillow, :mod:`dagger_gym.envs.text`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from dagger_gym.envs.quadrotor.control import euler_angles
from dagger_gym.envs.quadrotor.model import BODY_RADIUS
from dagger_gym.envs.text import draw_legend, draw_text

if TYPE_CHECKING:  # the simulation needs MuJoCo; drawing only reads its state
    from dagger_gym.envs.quadrotor.sim import QuadrotorSim

__all__ = ["Canvas", "draw_forest", "draw_hover"]

BACKGROUND = (235, 240, 230)
GRID = (218, 224, 212)
BORDER = (150, 150, 150)
TEXT = (40, 40, 40)
DRONE = (40, 60, 200)
TARGET = (210, 40, 40)
REACHED = (60, 170, 60)
GROUND = (90, 90, 90)


class Canvas:
    """An RGB image over a rectangle of the xy plane, with discs, lines and marks.

    Args:
        x_range: The world x shown left to right, m.
        y_range: The world y shown bottom to top, m.
        pixels_per_metre: The scale.
    """

    def __init__(
        self, x_range: tuple[float, float], y_range: tuple[float, float], pixels_per_metre: float
    ) -> None:
        """A blank canvas."""
        self.x0, self.y1 = x_range[0], y_range[1]
        self.scale = pixels_per_metre
        width = round((x_range[1] - x_range[0]) * pixels_per_metre)
        height = round((y_range[1] - y_range[0]) * pixels_per_metre)
        self.image = np.empty((height, width, 3), dtype=np.uint8)
        self.image[:] = BACKGROUND
        self._rows, self._columns = np.mgrid[0:height, 0:width]

    def to_pixels(self, x: float, y: float) -> tuple[float, float]:
        """(column, row) of a world point."""
        return (x - self.x0) * self.scale, (self.y1 - y) * self.scale

    def disc(self, x: float, y: float, radius: float, colour: tuple[int, int, int]) -> None:
        """A filled disc of ``radius`` metres."""
        column, row = self.to_pixels(x, y)
        r = max(radius * self.scale, 1.0)
        top, bottom = max(int(row - r), 0), min(int(row + r) + 2, self.image.shape[0])
        left, right = max(int(column - r), 0), min(int(column + r) + 2, self.image.shape[1])
        if top >= bottom or left >= right:
            return
        rows, columns = self._rows[top:bottom, left:right], self._columns[top:bottom, left:right]
        inside = (rows - row) ** 2 + (columns - column) ** 2 <= r * r
        self.image[top:bottom, left:right][inside] = colour

    def ring(self, x: float, y: float, radius: float, colour: tuple[int, int, int]) -> None:
        """A circle 2 pixels wide of ``radius`` metres."""
        column, row = self.to_pixels(x, y)
        angles = np.linspace(0.0, 2.0 * np.pi, 90)
        for width in (0.0, 1.0):
            r = radius * self.scale - width
            rows = np.round(row + r * np.sin(angles)).astype(int)
            columns = np.round(column + r * np.cos(angles)).astype(int)
            keep = (rows >= 0) & (rows < self.image.shape[0])
            keep &= (columns >= 0) & (columns < self.image.shape[1])
            self.image[rows[keep], columns[keep]] = colour

    def grid(self, spacing: float = 1.0) -> None:
        """Lines every ``spacing`` metres along x and y."""
        height, width = self.image.shape[:2]
        x1, y0 = self.x0 + width / self.scale, self.y1 - height / self.scale
        for x in np.arange(np.ceil(self.x0 / spacing), np.floor(x1 / spacing) + 1) * spacing:
            self.line((x, y0), (x, self.y1), GRID)
        for y in np.arange(np.ceil(y0 / spacing), np.floor(self.y1 / spacing) + 1) * spacing:
            self.line((self.x0, y), (x1, y), GRID)

    def line(
        self, start: tuple[float, float], end: tuple[float, float], colour: tuple[int, int, int]
    ) -> None:
        """A one-pixel line between two world points."""
        (c0, r0), (c1, r1) = self.to_pixels(*start), self.to_pixels(*end)
        n = int(max(abs(c1 - c0), abs(r1 - r0))) + 2
        columns = np.linspace(c0, c1, n).round().astype(int)
        rows = np.linspace(r0, r1, n).round().astype(int)
        keep = (
            (rows >= 0)
            & (rows < self.image.shape[0])
            & (columns >= 0)
            & (columns < self.image.shape[1])
        )
        self.image[rows[keep], columns[keep]] = colour

    def drone(self, x: float, y: float, yaw: float, radius: float) -> None:
        """The drone from above: a blue disc and a line toward its heading."""
        self.disc(x, y, radius, (40, 60, 200))
        tip = (x + 1.6 * radius * np.cos(yaw), y + 1.6 * radius * np.sin(yaw))
        self.line((x, y), tip, (250, 250, 250))


def draw_hover(
    sim: QuadrotorSim,
    waypoints: np.ndarray,
    reached: int,
    status: Sequence[str] = (),
    hover: bool = True,
) -> np.ndarray:
    """The hover and waypoints frame: from above (left), from the side and the legend (right).

    Each view is titled and gridded every metre; under the side view, the legend and the
    ``status`` lines (the step, the distance to the target...).

    Args:
        sim: The simulation, read only.
        waypoints: The targets, shape (n, 3); the first ``reached`` are drawn green, the
            others red, the current one ringed; numbered in the course's order.
        reached: How many waypoints were reached.
        status: Lines written under the legend.
        hover: The hover task (one target) rather than the waypoints (for the legend's words).

    Returns:
        A (300, 600, 3) uint8 image.
    """
    position = sim.position
    yaw = euler_angles(sim.data.qpos[3:7])[2]
    top = Canvas((-3.0, 3.0), (-3.0, 3.0), 50.0)  # x right, y up
    side = Canvas((-3.0, 3.0), (0.0, 3.5), 50.0)  # x right, z up
    top.grid()
    side.grid()
    for index, point in enumerate(waypoints):
        colour = REACHED if index < reached else TARGET
        for canvas, (u, v) in ((top, point[:2]), (side, point[::2])):
            canvas.disc(u, v, 0.06, colour)
            if not hover:  # the course's order
                column, row = canvas.to_pixels(u, v)
                draw_text(canvas.image, str(index + 1), round(row) - 19, round(column) + 9,
                          colour, 11)  # fmt: skip
    if reached < len(waypoints):
        current = waypoints[reached]
        top.ring(current[0], current[1], 0.18, TARGET)
        side.ring(current[0], current[2], 0.18, TARGET)
    top.drone(float(position[0]), float(position[1]), yaw, BODY_RADIUS)
    side.line((-3.0, 0.02), (3.0, 0.02), GROUND)
    tilt = sim.rotation()[:, 0]
    x, z = float(position[0]), float(position[2])
    reach = 1.6 * BODY_RADIUS
    arm = (reach * tilt[0], reach * tilt[2])
    side.line((x - arm[0], z - arm[1]), (x + arm[0], z + arm[1]), DRONE)
    side.disc(x, z, 0.06, DRONE)
    draw_text(top.image, "From above: x right, y up", 4, 6, TEXT, 12)
    draw_text(side.image, "From the side: x right, height up", 4, 6, TEXT, 12)
    draw_text(side.image, "ground", side.image.shape[0] - 17, side.image.shape[1] - 6, GROUND, 11,
              "right")  # fmt: skip
    legend = _legend_panel(top.image.shape[0] - side.image.shape[0], side.image.shape[1])
    items = [(DRONE, "drone (line: heading)"), (TARGET, "hover point" if hover else "waypoint")]
    if not hover:
        items.append((REACHED, "reached"))
    row = draw_legend(legend, items, 8, 8, TEXT, 12)
    for line in ("ring: current target; grid 1 m", *status):
        draw_text(legend, line, row + 2, 8, TEXT, 12)
        row += 17
    right = np.concatenate((side.image, legend), axis=0)
    right[:, 0] = BORDER
    right[side.image.shape[0]] = BORDER
    return np.concatenate((top.image, right), axis=1)


def _legend_panel(height: int, width: int) -> np.ndarray:
    panel = np.empty((height, width, 3), dtype=np.uint8)
    panel[:] = (247, 247, 244)
    return panel


def draw_forest(
    sim: QuadrotorSim,
    trees: np.ndarray,
    tree_radius: float,
    forest_length: float,
    corridor_half_width: float,
    max_range: float,
) -> np.ndarray:
    """The forest from above: the corridor, the goal line, the trees, the rays and the drone.

    Args:
        sim: The simulation, read only (its rangefinders give the rays).
        trees: The trees' positions, shape (n, 2).
        tree_radius: Their radius (m).
        forest_length: The goal line's x (m).
        corridor_half_width: The corridor's half width (m).
        max_range: The rangefinders' range (m): rays that hit nothing are drawn that long.
    """
    half = corridor_half_width + 1.5
    canvas = Canvas((-1.0, forest_length + 1.0), (-half, half), 20.0)
    for edge in (-corridor_half_width, corridor_half_width):
        canvas.line((-1.0, edge), (forest_length + 1.0, edge), (150, 150, 150))
    canvas.line((forest_length, -half), (forest_length, half), (40, 170, 40))
    x, y = float(sim.position[0]), float(sim.position[1])
    ranges = sim.ranges()
    for k in range(sim.n_rays):
        site = sim.data.site_xmat[sim.model.site(f"ray{k}").id].reshape(3, 3)[:, 2]
        distance = ranges[k] if 0 <= ranges[k] <= max_range else max_range
        end = (x + distance * site[0], y + distance * site[1])
        canvas.line((x, y), end, (230, 160, 60) if ranges[k] >= 0 else (200, 200, 200))
    for tx, ty in trees:
        canvas.disc(tx, ty, tree_radius, (110, 75, 40))
    canvas.drone(x, y, euler_angles(sim.data.qpos[3:7])[2], BODY_RADIUS)
    return canvas.image
