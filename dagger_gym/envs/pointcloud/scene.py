"""A synthetic urban street generated from a seed: the world a lidar scans.

The task is modelled on the VMR-Oakland data set (Munoz et al. 2009), the 3-D point-cloud
classification of Ross et al. 2011 ("Learning message-passing inference machines for structured
prediction", CVPR 2011; the reference thesis §4.2, "Table 1"): each point of an urban scan is
labelled one of :data:`CLASSES`. The street here runs along +x from 0 to ``street_length``; the
scene holds its geometric primitives as numpy arrays, all axis-aligned or vertical except the
wires:

- the ground, a gently sloped and undulating height field
  ``z = g(x, y) = c + s_x x + s_y y + sum_m a_m sin(k_m . (x, y) + phi_m)`` (a few centimetres
  to 15 cm of undulation, slopes of at most 3 %), infinite in extent;
- facades, axis-aligned boxes along both sides of the street (varied widths, depths, heights
  and setbacks, with gaps between some of them), reaching below the ground;
- finite cylinders: poles along both kerbs (radius 0.1-0.18 m, 6-10 m tall, about every
  16-22 m), tree trunks, and wires (radius 1-1.8 cm), each wire a sagging catenary sampled as
  a polyline of ``WIRE_SEGMENTS`` straight cylinders: two or three conductors side by side
  between consecutive poles of a kerb (hung from a crossarm reaching out over the road), some
  spans across the street, and service drops from poles to the facade behind them;
- vegetation, axis-aligned ellipsoids: tree crowns on the sidewalks (pruned back to
  ``KERB_CLEARANCE`` beyond the kerb, clear of the wires) and in the yards between buildings,
  and bushes before the facades. Crowns are porous
  (:mod:`~dagger_gym.envs.pointcloud.lidar` stops a ray inside one at an exponentially
  distributed depth, or lets it through); trunks are labelled vegetation too;
- the sensor's trajectory, a polyline along the right lane at ``SENSOR_HEIGHT`` above the
  ground.

Wire and pole are the rare classes, as in the data set; the generator's constants are tuned so
that a scan's class shares resemble VMR-Oakland's (ground and facade together about 85 %,
vegetation about 12 %, poles about 1.5 %, wires about 0.8 %, averaged over seeds).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

__all__ = [
    "CLASSES",
    "FACADE",
    "GROUND",
    "POLE",
    "SENSOR_HEIGHT",
    "VEGETATION",
    "WIRE",
    "Scene",
    "make_scene",
]

CLASSES: tuple[str, ...] = ("vegetation", "wire", "pole", "ground", "facade")
"""The five VMR-Oakland classes; a label is an index into this tuple."""
VEGETATION, WIRE, POLE, GROUND, FACADE = range(5)

SENSOR_HEIGHT = 2.0
"""Metres above the ground of the scanner's head."""
ROAD_HALF_WIDTH = 5.0
"""Metres from the street's centre line to the kerbs."""
LANE_OFFSET = -2.0
"""The trajectory's y (metres): the right-hand lane."""
MARGIN = 30.0
"""Metres of street built beyond both ends of the trajectory (the scanner sees up to 40 m)."""
KERB_CLEARANCE = 1.0
"""Metres beyond the kerb that tree crowns are pruned back to (the poles stand within 0.6 m)."""
WIRE_SEGMENTS = 6
"""Straight cylinders per wire span."""


@dataclass(frozen=True, eq=False)
class Scene:
    """The primitives of one street and the sensor's path, in metres (x along the street).

    Attributes:
        street_length: Length of the trajectory along x.
        ground_plane: ``(c, s_x, s_y)``: the ground's linear part, shape (3,).
        ground_waves: One row ``(a, k_x, k_y, phi)`` per undulation, shape (m, 4).
        box_min: Lower corners of the facade boxes, shape (b, 3).
        box_max: Upper corners of the facade boxes, shape (b, 3).
        cylinder_start: One end of each finite cylinder's axis, shape (c, 3).
        cylinder_end: The other end, shape (c, 3).
        cylinder_radius: Radii, shape (c,).
        cylinder_label: Each cylinder's class (``POLE``, ``WIRE`` or ``VEGETATION`` for a
            trunk), shape (c,), int64.
        ellipsoid_centre: Centres of the vegetation ellipsoids, shape (e, 3).
        ellipsoid_axes: Their semi-axes along x, y and z, shape (e, 3).
        ellipsoid_depth: Mean free path of a ray inside each (metres; 0 for a solid one),
            shape (e,).
        trajectory: The sensor's path, a polyline of positions, shape (p, 3) with p >= 1.
    """

    street_length: float
    ground_plane: np.ndarray
    ground_waves: np.ndarray
    box_min: np.ndarray
    box_max: np.ndarray
    cylinder_start: np.ndarray
    cylinder_end: np.ndarray
    cylinder_radius: np.ndarray
    cylinder_label: np.ndarray
    ellipsoid_centre: np.ndarray
    ellipsoid_axes: np.ndarray
    ellipsoid_depth: np.ndarray
    trajectory: np.ndarray

    def ground_height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The ground's height ``g(x, y)`` (metres), elementwise."""
        c, sx, sy = self.ground_plane
        z = c + sx * np.asarray(x, dtype=np.float64) + sy * np.asarray(y, dtype=np.float64)
        for a, kx, ky, phi in self.ground_waves:
            z = z + a * np.sin(kx * x + ky * y + phi)
        return z

    def ground_gradient(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The ground's slopes ``(dg/dx, dg/dy)``, elementwise."""
        _, sx, sy = self.ground_plane
        gx = np.full(np.shape(x), sx, dtype=np.float64)
        gy = np.full(np.shape(y), sy, dtype=np.float64)
        for a, kx, ky, phi in self.ground_waves:
            c = a * np.cos(kx * x + ky * y + phi)
            gx = gx + kx * c
            gy = gy + ky * c
        return gx, gy


class _Builder:
    """Collects the primitives while :func:`make_scene` walks along the street."""

    def __init__(self, plane: np.ndarray, waves: np.ndarray) -> None:
        self.plane, self.waves = plane, waves
        self.boxes: list[tuple[np.ndarray, np.ndarray]] = []
        self.cylinders: list[tuple[np.ndarray, np.ndarray, float, int]] = []
        self.ellipsoids: list[tuple[np.ndarray, np.ndarray, float]] = []

    def ground(self, x: float, y: float) -> float:
        c, sx, sy = self.plane
        z = c + sx * x + sy * y
        for a, kx, ky, phi in self.waves:
            z += a * np.sin(kx * x + ky * y + phi)
        return float(z)

    def cylinder(self, start: np.ndarray, end: np.ndarray, radius: float, label: int) -> None:
        self.cylinders.append((np.asarray(start, float), np.asarray(end, float), radius, label))

    def wire(self, a: np.ndarray, b: np.ndarray, sag: float, radius: float) -> None:
        """A catenary-like span from ``a`` to ``b`` sagging ``sag`` metres at its middle."""
        s = np.linspace(0.0, 1.0, WIRE_SEGMENTS + 1)[:, None]
        points = a + s * (b - a)
        points[:, 2] -= 4.0 * sag * s[:, 0] * (1.0 - s[:, 0])
        for p, q in itertools.pairwise(points):
            self.cylinder(p, q, radius, WIRE)


def _facades(build: _Builder, rng: np.random.Generator, length: float) -> list[list[float]]:
    """Boxes along both sides; returns each side's ``[x0, x1, y_face]`` fronts."""
    fronts: list[list[float]] = []
    for side in (-1.0, 1.0):
        x = -MARGIN - rng.uniform(0.0, 8.0)
        while x < length + MARGIN:
            width = rng.uniform(6.0, 18.0)
            face = ROAD_HALF_WIDTH + rng.uniform(3.0, 6.5)
            depth = rng.uniform(8.0, 15.0)
            height = rng.uniform(6.0, 20.0)
            x0, x1 = x, x + width
            near, far = side * face, side * (face + depth)
            base = min(build.ground(xx, yy) for xx in (x0, x1) for yy in (near, far))
            build.boxes.append(
                (
                    np.array([x0, min(near, far), base - 1.0]),
                    np.array([x1, max(near, far), base + 1.0 + height]),
                )
            )
            fronts.append([x0, x1, near])
            x = x1 + (rng.uniform(2.0, 7.0) if rng.random() < 0.35 else 0.0)
    return fronts


def _face_at(fronts: list[list[float]], x: float, side: float) -> float | None:
    """The y of the facade front at ``x`` on ``side`` (None in a gap)."""
    for x0, x1, y in fronts:
        if x0 <= x <= x1 and np.sign(y) == side:
            return y
    return None


def _poles_and_wires(
    build: _Builder, rng: np.random.Generator, length: float, fronts: list[list[float]]
) -> list[float]:
    """Poles along both kerbs, wires between them and to the facades; returns the poles' x."""
    pole_xs: list[float] = []
    tops: dict[float, list[np.ndarray]] = {-1.0: [], 1.0: []}
    for side in (-1.0, 1.0):
        spacing = rng.uniform(16.0, 22.0)
        x = rng.uniform(-spacing, 0.0) - 4.0
        while x < length + 12.0:
            y = side * (ROAD_HALF_WIDTH + rng.uniform(0.3, 0.6))
            z0 = build.ground(x, y)
            height = rng.uniform(6.0, 10.0)
            top = np.array([x, y, z0 + height])
            build.cylinder(np.array([x, y, z0 - 0.2]), top, rng.uniform(0.1, 0.18), POLE)
            tops[side].append(top)
            pole_xs.append(x)
            x += spacing + rng.uniform(-1.5, 1.5)
    for side, side_tops in tops.items():
        # The conductors hang side by side from a crossarm 0.3 m below the pole's top, which
        # reaches out over the road (away from the trees).
        conductors = int(rng.integers(2, 4))
        offsets = -side * np.arange(conductors) * rng.uniform(0.4, 0.7)
        radius = rng.uniform(0.01, 0.018)
        for a, b in itertools.pairwise(side_tops):
            sag = rng.uniform(0.25, 0.7)
            for offset in offsets:
                shift = np.array([0.0, offset, -0.3])
                build.wire(a + shift, b + shift, sag, radius)
        for top in side_tops:
            face = _face_at(fronts, float(top[0]), side)
            if face is not None and rng.random() < 0.4:
                end = np.array([top[0] + rng.uniform(-1.5, 1.5), face, 0.0])
                end[2] = max(top[2] - rng.uniform(0.8, 2.0), build.ground(end[0], face) + 3.5)
                build.wire(top - [0.0, 0.0, 0.3], end, rng.uniform(0.1, 0.3), 0.012)
    for a in tops[-1.0]:
        if rng.random() < 0.5:
            b = min(tops[1.0], key=lambda t: abs(t[0] - a[0]))
            build.wire(a - [0.0, 0.0, 0.4], b - [0.0, 0.0, 0.4], rng.uniform(0.3, 0.8), 0.012)
    return pole_xs


def _vegetation(
    build: _Builder,
    rng: np.random.Generator,
    length: float,
    fronts: list[list[float]],
    pole_xs: list[float],
) -> None:
    """Trees on the sidewalks (clear of the wires), in the yards, and bushes before the facades."""
    for side in (-1.0, 1.0):
        x = rng.uniform(-MARGIN, -MARGIN + 10.0)
        while x < length + MARGIN:
            y = side * (ROAD_HALF_WIDTH + rng.uniform(2.0, 2.8))
            face = _face_at(fronts, x, side)
            room = face is None or abs(face) > abs(y) + 0.6
            if room and min(abs(x - p) for p in pole_xs) > 3.0 and rng.random() < 0.9:
                z0 = build.ground(x, y)
                trunk = rng.uniform(2.2, 3.5)
                build.cylinder(
                    np.array([x, y, z0 - 0.2]),
                    np.array([x, y, z0 + trunk + 0.8]),
                    rng.uniform(0.1, 0.22),
                    VEGETATION,
                )
                axes = np.array([rng.uniform(1.7, 3.0), 0.0, rng.uniform(1.6, 2.9)])
                # Pruned clear of the kerb's wires (line clearance).
                clearance = abs(y) - (ROAD_HALF_WIDTH + KERB_CLEARANCE)
                axes[1] = min(axes[0] * rng.uniform(0.85, 1.15), clearance)
                centre = np.array([x, y, z0 + trunk + axes[2]])
                build.ellipsoids.append((centre, axes, rng.uniform(0.25, 0.6)))
            x += rng.uniform(4.5, 8.5)
        row = [f for f in fronts if np.sign(f[2]) == side]
        for (_, gap0, face0), (gap1, _, face1) in itertools.pairwise(row):
            if gap1 - gap0 > 2.0:  # a yard between two buildings: a large tree in it
                x = 0.5 * (gap0 + gap1)
                y = side * (max(abs(face0), abs(face1)) + rng.uniform(1.0, 4.0))
                z0 = build.ground(x, y)
                trunk = rng.uniform(2.0, 3.5)
                top = np.array([x, y, z0 + trunk + 0.8])
                build.cylinder(np.array([x, y, z0 - 0.2]), top, rng.uniform(0.15, 0.3), VEGETATION)
                axes = rng.uniform([2.0, 2.0, 2.0], [3.5, 3.5, 3.5])
                centre = np.array([x, y, z0 + trunk + axes[2]])
                build.ellipsoids.append((centre, axes, rng.uniform(0.25, 0.6)))
        for x0, x1, face in row:
            if rng.random() > 0.8:
                continue
            n = int(rng.integers(1, 5))
            for bx in rng.uniform(x0 + 1.0, x1 - 1.0, n):
                axes = np.array([rng.uniform(0.8, 1.8), rng.uniform(0.5, 0.9), 0.0])
                axes[2] = rng.uniform(0.6, 1.2)
                by = face - side * (axes[1] + 0.1)
                centre = np.array([bx, by, build.ground(bx, by) + 0.3 * axes[2]])
                build.ellipsoids.append((centre, axes, rng.uniform(0.15, 0.3)))


def make_scene(seed: int, street_length: float = 60.0) -> Scene:
    """Generate a street from ``numpy.random.default_rng(seed)``.

    Args:
        seed: The random seed (a non-negative int); the same seed gives the same scene.
        street_length: Metres of trajectory along the street (e.g. 60.0); the street is built
            ``MARGIN`` metres beyond both ends.

    Returns:
        The scene.

    Raises:
        ValueError: ``seed`` is not a non-negative int or ``street_length`` is not positive.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative int (e.g. 0), got {seed!r}.")
    if (
        isinstance(street_length, bool)
        or not isinstance(street_length, int | float | np.integer)
        or not street_length > 0
    ):
        raise ValueError(
            f"street_length must be a positive number of metres (e.g. 60.0), got {street_length!r}."
        )
    length = float(street_length)
    rng = np.random.default_rng(seed)
    plane = np.array([0.0, rng.uniform(-0.03, 0.03), rng.uniform(-0.01, 0.01)])
    n_waves = 3
    wavelength = rng.uniform(12.0, 40.0, n_waves)
    heading = rng.uniform(0.0, 2.0 * np.pi, n_waves)
    k = 2.0 * np.pi / wavelength
    waves = np.column_stack(
        [
            rng.uniform(0.03, 0.08, n_waves),
            k * np.cos(heading),
            k * np.sin(heading),
            rng.uniform(0.0, 2.0 * np.pi, n_waves),
        ]
    )
    build = _Builder(plane, waves)
    fronts = _facades(build, rng, length)
    pole_xs = _poles_and_wires(build, rng, length, fronts)
    _vegetation(build, rng, length, fronts, pole_xs)

    xs = np.linspace(0.0, length, max(2, int(np.ceil(length / 0.5)) + 1))
    ys = np.full_like(xs, LANE_OFFSET)
    trajectory = np.column_stack(
        [xs, ys, [build.ground(x, y) + SENSOR_HEIGHT for x, y in zip(xs, ys, strict=True)]]
    )
    cyl = build.cylinders
    ell = build.ellipsoids
    return Scene(
        street_length=length,
        ground_plane=plane,
        ground_waves=waves,
        box_min=np.array([b[0] for b in build.boxes]).reshape(-1, 3),
        box_max=np.array([b[1] for b in build.boxes]).reshape(-1, 3),
        cylinder_start=np.array([c[0] for c in cyl]).reshape(-1, 3),
        cylinder_end=np.array([c[1] for c in cyl]).reshape(-1, 3),
        cylinder_radius=np.array([c[2] for c in cyl], dtype=np.float64),
        cylinder_label=np.array([c[3] for c in cyl], dtype=np.int64),
        ellipsoid_centre=np.array([e[0] for e in ell]).reshape(-1, 3),
        ellipsoid_axes=np.array([e[1] for e in ell]).reshape(-1, 3),
        ellipsoid_depth=np.array([e[2] for e in ell], dtype=np.float64),
        trajectory=trajectory,
    )
