"""A closed kart track generated from a seed: its centre line and its textured raster.

The centre line is a star-shaped polar curve ``r(theta) = R (1 + sum_k a_k cos(k theta + phi_k))``
with random harmonics k = 2..7, so it is closed, smooth and never crosses itself; the higher
harmonics make the sharper bends, and their random amplitudes make every track's bends vary. The
amplitudes are shrunk until the tightest bend is wider than ``min_bend_radius`` and no two distant
parts of the road come close, then the radius is scaled so that the lap is ``length`` metres long.

The raster is a top-down picture of the track (asphalt with a dashed centre line, its shade
changing every ``SECTION_LENGTH`` metres, red and white kerbs at the edges, grass strewn with
landmarks around), drawn once per track so that an observation is a lookup of a
few hundred pixels (:mod:`dagger_gym.envs.kart.camera`); tracks are cached by their arguments.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

__all__ = ["MIN_BEND_RADIUS", "ROAD_WIDTH", "TRACK_LENGTH", "Track", "make_track"]

TRACK_LENGTH = 1600.0
"""Metres per lap by default: 1,000 steps at the default 8 m/s and 5 Hz."""
ROAD_WIDTH = 4.0
"""Metres, kerbs included, by default: a kart on the centre line has 2 m to either edge."""
MIN_BEND_RADIUS = 6.0
"""Metres: the tightest bend of the default tracks, as tight as the kart can turn."""

SAMPLE_SPACING = 0.5
"""Metres between centre-line samples (about; the lap is an integer number of them)."""
RASTER_RESOLUTION = 0.25
"""Metres per raster pixel."""
RASTER_MARGIN = 40.0
"""Metres of grass around the track's bounding box, more than the camera sees."""
KERB_WIDTH = 0.8
LINE_WIDTH = 0.3

ASPHALT = np.array([105, 105, 112], dtype=np.float64)
GRASS = np.array([62, 128, 52], dtype=np.float64)
KERB_RED = np.array([205, 40, 35], dtype=np.float64)
KERB_WHITE = np.array([235, 235, 235], dtype=np.float64)
LINE = np.array([230, 225, 140], dtype=np.float64)
SCENERY = np.array(
    [
        [34, 80, 30],
        [20, 60, 25],
        [120, 120, 118],
        [200, 180, 120],
        [60, 90, 170],
        [170, 60, 140],
        [220, 200, 60],
    ],
    dtype=np.float64,
)
"""Colours of the off-road objects: trees, bushes, rocks, sand, water, flowers, hay."""
SCENERY_DENSITY = 1.0 / 60.0
"""Objects per square metre of raster."""
SECTION_LENGTH = 20.0
"""Metres of road with one asphalt shade."""
SECTION_SHADE = 30.0
"""Largest change of a section's asphalt colour, per channel."""


@dataclass(frozen=True)
class Track:
    """A closed track: centre-line samples and the raster it is drawn in.

    Attributes:
        points: Centre-line samples as complex numbers ``x + 1j y`` (metres), shape (n,).
        tangents: Unit tangents at the samples (complex), shape (n,).
        headings: The tangents' angles (radians, unwrapped), shape (n,).
        curvatures: Signed curvature at the samples (1/m, positive to the left), shape (n,).
        spacing: Metres between consecutive samples (``length / n``).
        half_width: Half the road's width (metres), kerbs included.
        raster: The top-down picture, packed ``R | G << 8 | B << 16`` (uint32), shape (H, W).
        gray_raster: Its luminance (uint8), shape (H, W).
        origin: World coordinates (complex) of the raster's pixel (0, 0) corner.
        resolution: Metres per raster pixel.
    """

    points: np.ndarray
    tangents: np.ndarray
    headings: np.ndarray
    curvatures: np.ndarray
    spacing: float
    half_width: float
    raster: np.ndarray
    gray_raster: np.ndarray
    origin: complex
    resolution: float

    @property
    def n_samples(self) -> int:
        """The number of centre-line samples."""
        return int(self.points.shape[0])

    @property
    def length(self) -> float:
        """The lap's length (metres)."""
        return self.spacing * self.n_samples

    def rgb_raster(self) -> np.ndarray:
        """The raster as an (H, W, 3) uint8 image (row 0 is the smallest y)."""
        return self.raster.view(np.uint8).reshape(*self.raster.shape, 4)[..., :3]

    @functools.cached_property
    def rgb_table(self) -> np.ndarray:
        """The raster's pixels as rows of (R, G, B), shape (H * W, 3), read-only."""
        table = np.ascontiguousarray(self.rgb_raster().reshape(-1, 3))
        table.setflags(write=False)
        return table


def _polar_curve(amplitudes: np.ndarray, phases: np.ndarray, n: int) -> np.ndarray:
    theta = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    harmonics = np.arange(2, 2 + amplitudes.size)[:, None]
    radius = 1.0 + (amplitudes[:, None] * np.cos(harmonics * theta + phases[:, None])).sum(0)
    return radius * np.exp(1j * theta)


def _resample(curve: np.ndarray, length: float) -> np.ndarray:
    """The closed curve scaled to ``length`` and resampled at equal arc length."""
    closed = np.append(curve, curve[0])
    arc = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(closed)))])
    scaled = closed * (length / arc[-1])
    arc *= length / arc[-1]
    n = round(length / SAMPLE_SPACING)
    s = np.arange(n) * (length / n)
    return np.interp(s, arc, scaled.real) + 1j * np.interp(s, arc, scaled.imag)


def _geometry(points: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    forward = np.roll(points, -1) - np.roll(points, 1)
    tangents = forward / np.abs(forward)
    headings = np.unwrap(np.angle(tangents))
    turn = np.angle(np.roll(tangents, -1) * np.conj(np.roll(tangents, 1)))
    return tangents, headings, turn / (2.0 * spacing)


def _too_close(points: np.ndarray, spacing: float, clearance: float) -> bool:
    """Whether two parts of the road more than a bend apart come within ``clearance``."""
    coarse = points[:: max(1, round(2.0 / spacing))]
    gaps = np.abs(coarse[:, None] - coarse[None, :])
    n = coarse.size
    index = np.arange(n)
    apart = np.abs(index[:, None] - index[None, :])
    along = np.minimum(apart, n - apart) * (spacing * points.size / n)
    return bool(np.any(gaps[along > 3.0 * clearance] < clearance))


def _centre_line(seed: int, length: float, half_width: float, min_bend_radius: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n_harmonics = 6
    harmonics = np.arange(2, 2 + n_harmonics)
    amplitudes = rng.uniform(0.2, 1.0, n_harmonics) * 0.9 / harmonics ** rng.uniform(0.6, 1.2)
    phases = rng.uniform(0.0, 2.0 * np.pi, n_harmonics)
    clearance = 2.0 * (half_width + 4.0)
    for _ in range(60):
        points = _resample(_polar_curve(amplitudes, phases, 8192), length)
        spacing = length / points.size
        curvature = np.abs(_geometry(points, spacing)[2])
        smooth = np.convolve(np.tile(curvature, 3), np.ones(5) / 5, "same")[
            points.size : -points.size
        ]
        if smooth.max() * min_bend_radius <= 1.0 and not _too_close(points, spacing, clearance):
            return points
        amplitudes = amplitudes * 0.9
    raise ValueError(
        f"Could not generate a track of length {length} m with bends wider than "
        f"{min_bend_radius} m; use a longer track or a smaller min_bend_radius."
    )


def _scatter_scenery(image: np.ndarray, rng: np.random.Generator, res: float) -> None:
    """Stamp discs of random size and colour: landmarks that vary along the lap, as a game's."""
    height, width = image.shape[:2]
    count = int(SCENERY_DENSITY * height * width * res * res)
    centres = rng.uniform(0, 1, (count, 2)) * (height, width)
    radii = rng.uniform(1.0, 4.0, count) / res
    colours = SCENERY[rng.integers(len(SCENERY), size=count)] + rng.normal(0, 12, (count, 3))
    for (row, col), radius, colour in zip(centres, radii, colours, strict=True):
        r0, r1 = max(int(row - radius), 0), min(int(row + radius) + 1, height)
        c0, c1 = max(int(col - radius), 0), min(int(col + radius) + 1, width)
        rr, cc = np.ogrid[r0:r1, c0:c1]
        inside = (rr - row) ** 2 + (cc - col) ** 2 <= radius * radius
        image[r0:r1, c0:c1][inside] = colour


def _draw(
    points: np.ndarray, tangents: np.ndarray, spacing: float, half_width: float, seed: int
) -> tuple[np.ndarray, np.ndarray, complex]:
    """The raster: grass everywhere, then the road band stamped along the centre line."""
    res = RASTER_RESOLUTION
    low = complex(points.real.min() - RASTER_MARGIN, points.imag.min() - RASTER_MARGIN)
    high = complex(points.real.max() + RASTER_MARGIN, points.imag.max() + RASTER_MARGIN)
    width, height = int((high - low).real / res) + 1, int((high - low).imag / res) + 1
    rng = np.random.default_rng(seed + 7919)
    # Texture at two scales (1 m patches and single pixels) so that the image has edges to see.
    patches = np.kron(rng.normal(0.0, 1.0, (height // 4 + 1, width // 4 + 1)), np.ones((4, 4)))
    grain = patches[:height, :width] * 0.6 + rng.normal(0.0, 0.8, (height, width))
    image = GRASS + 14.0 * grain[..., None] * np.array([0.7, 1.0, 0.5])
    _scatter_scenery(image, rng, res)

    sub = 4  # stamps per sample along the line and per pixel across it, so no pixel is skipped
    reach = half_width + 2.0
    steps = np.arange(points.size * sub) / sub
    base = np.floor(steps).astype(np.intp)
    frac = steps - base
    line = points[base] * (1 - frac) + np.roll(points, -1)[base] * frac
    normal = 1j * tangents[base]
    offsets = np.arange(-reach, reach, res / sub)
    stamps = line[:, None] + normal[:, None] * offsets[None, :]
    cols = ((stamps.real - low.real) / res).astype(np.intp).ravel()
    rows = ((stamps.imag - low.imag) / res).astype(np.intp).ravel()
    lateral = np.broadcast_to(np.abs(offsets)[None, :], stamps.shape).ravel()
    along = np.broadcast_to((steps * spacing)[:, None], stamps.shape).ravel()

    road = lateral < half_width
    colour = np.broadcast_to(GRASS, (lateral.size, 3)).copy()
    section = np.floor(along / SECTION_LENGTH).astype(np.intp)
    shades = rng.uniform(-1.0, 1.0, (section.max() + 1, 3)) * SECTION_SHADE
    asphalt = ASPHALT + shades[section] + 9.0 * grain[rows, cols][:, None]
    colour[road] = asphalt[road]
    kerb = road & (lateral >= half_width - KERB_WIDTH)
    red = (np.floor(along / 2.0) % 2 == 0)[:, None]
    colour[kerb] = np.where(red, KERB_RED, KERB_WHITE)[kerb]
    dashes = road & (lateral < LINE_WIDTH / 2) & (np.floor(along / 3.0) % 2 == 0)
    colour[dashes] = LINE
    shoulder = ~road  # a strip of darker grass just off the road marks the edge from afar
    colour[shoulder] = (GRASS * 0.75 + 8.0 * grain[rows, cols][:, None])[shoulder]
    image[rows, cols] = colour

    rgb = np.clip(image, 0, 255).astype(np.uint8)
    packed = rgb[..., 0].astype(np.uint32) | rgb[..., 1].astype(np.uint32) << 8
    packed |= rgb[..., 2].astype(np.uint32) << 16
    gray = np.clip(rgb @ np.array([0.299, 0.587, 0.114]), 0, 255).astype(np.uint8)
    return packed, gray, low


@functools.lru_cache(maxsize=8)
def make_track(
    seed: int = 0,
    length: float = TRACK_LENGTH,
    width: float = ROAD_WIDTH,
    min_bend_radius: float = MIN_BEND_RADIUS,
) -> Track:
    """The track of ``seed`` (cached: envs built alike share one read-only copy).

    Args:
        seed: Decides the shape and the texture.
        length: The lap's length (metres).
        width: The road's width (metres), kerbs included.
        min_bend_radius: The tightest bend's radius (metres); at least ``width``.

    Returns:
        The track.

    Raises:
        ValueError: For a width or bend radius that cannot make a track.
    """
    if not width > 0 or not length >= 50 * width:
        raise ValueError(f"Need width > 0 and length >= 50 * width, got {width=}, {length=}.")
    if not min_bend_radius >= width:
        raise ValueError(
            f"min_bend_radius ({min_bend_radius}) must be at least the road's width ({width}), "
            "or the road would fold over itself on the inside of a bend."
        )
    half_width = width / 2.0
    points = _centre_line(int(seed), float(length), half_width, float(min_bend_radius))
    spacing = float(length) / points.size
    tangents, headings, curvatures = _geometry(points, spacing)
    raster, gray, origin = _draw(points, tangents, spacing, half_width, int(seed))
    for array in (points, tangents, headings, curvatures, raster, gray):
        array.setflags(write=False)
    return Track(
        points, tangents, headings, curvatures, spacing, half_width, raster, gray, origin,
        RASTER_RESOLUTION,
    )  # fmt: skip
