"""A rotating multi-beam lidar scanning a :class:`~dagger_gym.envs.pointcloud.scene.Scene`.

The synthetic counterpart of the VMR-Oakland scans (Munoz et al. 2009) of Ross et al. 2011
(reference §4.2, "Table 1"). The scanner's head carries ``len(BEAM_ELEVATIONS)`` beams at
fixed elevations, in two blocks (one looking down at the street, one up at the facades, poles
and wires), and spins about the vertical while it drives along the scene's trajectory. It is
sampled at random instants: a *firing* has a position drawn uniformly along the trajectory and
an azimuth drawn uniformly in [0, 2 pi), and shoots all the beams at once. The rays are
intersected with the primitives in numpy, ``CHUNK_FIRINGS`` firings at a time so that the
rays x primitives arrays stay small:

- the ground height field: marching along the ray in ``GROUND_STEP`` steps to bracket the
  first sign change of ``o_z + t d_z - g(o_x + t d_x, o_y + t d_y)``, then a secant step and a
  few Newton steps inside the bracket;
- facade boxes: the slab test;
- poles, trunks and wires: finite cylinders of any axis (quadratic in the ray parameter, the
  hit kept when it lies between the two ends);
- vegetation ellipsoids: a unit sphere after scaling by the semi-axes; a crown is porous, so a
  ray entering it stops at an exponentially distributed depth (the ellipsoid's mean free path)
  and passes through when that depth exceeds the chord.

Cylinders and ellipsoids are first screened per firing: seen from above, each lies within a
known distance of a segment, which subtends an interval of azimuths from the firing's origin;
only the primitives whose interval holds the firing's azimuth are intersected exactly (the
result is the same as testing them all, measured to 1e-11 m).

The nearest hit within ``max_range`` wins (occlusion); Gaussian noise is added to its range.
The point density falls with range only through the angular sampling. Wires, being 1-2 cm
thick, are hit by few rays, which makes wire and pole the rare classes, as in the data set.
"""

from __future__ import annotations

import numpy as np

from dagger_gym.envs.pointcloud.scene import FACADE, GROUND, VEGETATION, Scene

__all__ = ["BEAM_ELEVATIONS", "MAX_RANGE", "RANGE_NOISE", "cast_rays", "firing_rays", "scan"]

BEAM_ELEVATIONS = np.radians(np.concatenate([np.linspace(-30, -1, 12), np.linspace(12, 60, 20)]))
"""The beams' elevations above the horizontal (radians): a lower block of 12 beams from -30 to
-1 degrees (the ground), an upper block of 20 from 12 to 60 degrees (facades, poles, wires)."""
MAX_RANGE = 40.0
"""Metres: farther hits are dropped."""
RANGE_NOISE = 0.025
"""Standard deviation (metres) of the Gaussian noise on a hit's range."""
CHUNK_FIRINGS = 128
"""Firings per batch of rays (times the beams: 4,096 rays per batch)."""
NEWTON_STEPS = 3
"""Newton steps refining a ray's crossing of the ground."""
GROUND_STEP = 2.0
"""Metres between the samples that bracket a ray's crossing of the ground."""
MAX_BATCHES = 10_000
"""Batches :func:`scan` shoots before it gives up (a scene that returns no hits)."""


def firing_rays(
    scene: Scene, n_firings: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Rays of ``n_firings`` firings at random positions along the trajectory and azimuths.

    Args:
        scene: The scene (its ``trajectory``).
        n_firings: How many firings (each shoots every beam).
        rng: The random generator.

    Returns:
        ``(origins, directions)``: one origin per firing, shape (n_firings, 3), and the unit
        directions of its beams, shape (n_firings, n_beams, 3), float64.
    """
    path = scene.trajectory
    if len(path) == 1:
        origins = np.repeat(path, n_firings, axis=0)
    else:
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        s = rng.uniform(0.0, arc[-1], n_firings)
        origins = np.column_stack([np.interp(s, arc, path[:, j]) for j in range(3)])
    azimuth = rng.uniform(0.0, 2.0 * np.pi, n_firings)[:, None]
    elevation = BEAM_ELEVATIONS[None, :]
    cos_e = np.cos(elevation)
    directions = np.stack(
        np.broadcast_arrays(cos_e * np.cos(azimuth), cos_e * np.sin(azimuth), np.sin(elevation)),
        axis=-1,
    )
    return origins, directions


def _ground(scene: Scene, o: np.ndarray, d: np.ndarray, max_range: float) -> np.ndarray:
    """Ray parameter of the first ground hit within ``max_range`` (``inf`` for none).

    The height above the ground ``f(t) = o_z + t d_z - g(o_x + t d_x, o_y + t d_y)`` is
    sampled every ``GROUND_STEP`` metres along the ray; the first sign change brackets the hit,
    which a secant step and ``NEWTON_STEPS`` Newton steps (kept inside the bracket) refine.
    """
    t_hit = np.full(len(o), np.inf)
    rows = np.flatnonzero(d[:, 2] < 0.2)  # steeper rays cannot meet a ground this gentle
    if len(rows) == 0:
        return t_hit
    o, d = o[rows], d[rows]
    samples = np.linspace(0.0, max_range + GROUND_STEP, int(np.ceil(max_range / GROUND_STEP)) + 2)

    def height(t: np.ndarray) -> np.ndarray:
        x, y = o[:, 0, None] + t * d[:, 0, None], o[:, 1, None] + t * d[:, 1, None]
        return o[:, 2, None] + t * d[:, 2, None] - scene.ground_height(x, y)

    f = height(samples[None])
    below = f <= 0.0
    crossed = np.flatnonzero(below.any(axis=1) & (f[:, 0] > 0.0))
    if len(crossed) == 0:
        return t_hit
    o, d, f = o[crossed], d[crossed], f[crossed]
    k = below[crossed].argmax(axis=1)
    lo, hi = samples[k - 1], samples[k]
    f_lo, f_hi = f[np.arange(len(k)), k - 1], f[np.arange(len(k)), k]
    t = lo + (hi - lo) * f_lo / (f_lo - f_hi)
    for _ in range(NEWTON_STEPS):
        x, y = o[:, 0] + t * d[:, 0], o[:, 1] + t * d[:, 1]
        value = o[:, 2] + t * d[:, 2] - scene.ground_height(x, y)
        gx, gy = scene.ground_gradient(x, y)
        slope = d[:, 2] - gx * d[:, 0] - gy * d[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(slope < -1e-12, value / slope, 0.0)
        t = np.clip(t - step, lo, hi)
    t_hit[rows[crossed]] = t
    return t_hit


def _boxes(scene: Scene, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Ray parameter of the nearest facade box hit (``inf`` for none)."""
    if len(scene.box_min) == 0:
        return np.full(len(o), np.inf)
    inverse = 1.0 / np.where(np.abs(d) < 1e-12, 1e-12, d)
    near = np.full((len(o), len(scene.box_min)), -np.inf)
    far = np.full_like(near, np.inf)
    for j in range(3):
        a = (scene.box_min[None, :, j] - o[:, j, None]) * inverse[:, j, None]
        b = (scene.box_max[None, :, j] - o[:, j, None]) * inverse[:, j, None]
        np.maximum(near, np.minimum(a, b), out=near)
        np.minimum(far, np.maximum(a, b), out=far)
    near[(near > far) | (near <= 0.0)] = np.inf
    return near.min(axis=1)


def _candidates(
    origins: np.ndarray,
    azimuth: np.ndarray,
    start: np.ndarray,
    end: np.ndarray,
    radius: np.ndarray,
    max_range: float,
) -> np.ndarray:
    """Which primitives each firing's vertical half-plane of azimuth can meet, shape (f, k).

    Seen from above, a primitive lies within ``radius`` of the segment from ``start`` to
    ``end`` (x, y; shape (k, 2)); from a firing's origin that stadium subtends an interval of
    azimuths (the shorter arc between the ends', widened by the radius), and a ray whose
    azimuth lies outside cannot hit the primitive.
    """
    a = start[None] - origins[:, None, :2]
    b = end[None] - origins[:, None, :2]
    ab = b - a
    span = np.einsum("fcj,fcj->fc", ab, ab)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.clip(np.where(span > 0, -np.einsum("fcj,fcj->fc", a, ab) / span, 0.0), 0.0, 1.0)
    closest = np.linalg.norm(a + u[..., None] * ab, axis=2)
    first = np.arctan2(a[..., 1], a[..., 0])
    turn = np.arctan2(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0], np.einsum("fcj,fcj->fc", a, b))
    margin = np.arcsin(np.minimum(1.0, radius[None] / np.maximum(closest, 1e-9)))
    off = np.remainder(azimuth[:, None] - first - 0.5 * turn + np.pi, 2.0 * np.pi) - np.pi
    inside = np.abs(off) <= 0.5 * np.abs(turn) + margin + 1e-9
    return (inside | (closest <= 1.01 * radius[None])) & (closest <= max_range + radius[None])


def _pairs(
    origins: np.ndarray,
    directions: np.ndarray,
    start: np.ndarray,
    end: np.ndarray,
    radius: np.ndarray,
    max_range: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The (firing, primitive) pairs of :func:`_candidates`, as two index arrays."""
    heading = directions[:, 0, :2]
    azimuth = np.arctan2(heading[:, 1], heading[:, 0])
    candidate = _candidates(origins, azimuth, start, end, radius, max_range)
    candidate[np.hypot(heading[:, 0], heading[:, 1]) < 1e-9] = True
    firing, primitive = np.nonzero(candidate)
    return firing, primitive


def _cylinders(
    scene: Scene, origins: np.ndarray, directions: np.ndarray, max_range: float
) -> tuple[np.ndarray, np.ndarray]:
    """Ray parameter and label of the nearest finite-cylinder hit (``inf`` and -1 for none).

    Args:
        scene: The scene.
        origins: One origin per firing, shape (f, 3).
        directions: The firings' unit directions, shape (f, b, 3); a firing's rays share one
            azimuth (or b is 1).
        max_range: Metres; cylinders farther from a firing are skipped.

    Returns:
        ``(t, labels)``, each of shape (f * b,).
    """
    n_firings, n_beams = directions.shape[:2]
    t_best = np.full(n_firings * n_beams, np.inf)
    labels = np.full(n_firings * n_beams, -1, dtype=np.int64)
    if len(scene.cylinder_radius) == 0:
        return t_best, labels
    firing, cyl = _pairs(
        origins,
        directions,
        scene.cylinder_start[:, :2],
        scene.cylinder_end[:, :2],
        scene.cylinder_radius,
        max_range,
    )
    if len(firing) == 0:
        return t_best, labels
    p0 = scene.cylinder_start[cyl]
    axis = scene.cylinder_end[cyl] - p0
    length = np.linalg.norm(axis, axis=1)
    axis /= length[:, None]
    w = origins[firing] - p0
    d = directions[firing]
    da = np.einsum("pbj,pj->pb", d, axis)
    wa = np.einsum("pj,pj->p", w, axis)[:, None]
    qa = 1.0 - da * da
    qb = np.einsum("pbj,pj->pb", d, w) - wa * da
    qc = np.einsum("pj,pj->p", w, w)[:, None] - wa * wa - scene.cylinder_radius[cyl, None] ** 2
    disc = qb * qb - qa * qc
    ok = (disc >= 0.0) & (qa > 1e-12)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (-qb - np.sqrt(np.where(ok, disc, 0.0))) / np.where(ok, qa, 1.0)
    s = wa + t * da
    ok &= (t > 0.0) & (s >= 0.0) & (s <= length[:, None])
    pair, beam = np.nonzero(ok)
    if len(pair) == 0:
        return t_best, labels
    rays = firing[pair] * n_beams + beam
    t = t[pair, beam]
    order = np.lexsort((t, rays))
    first = order[np.unique(rays[order], return_index=True)[1]]
    t_best[rays[first]] = t[first]
    labels[rays[first]] = scene.cylinder_label[cyl[pair[first]]]
    return t_best, labels


def _ellipsoids(
    scene: Scene,
    origins: np.ndarray,
    directions: np.ndarray,
    rng: np.random.Generator,
    max_range: float,
) -> np.ndarray:
    """Ray parameter of the nearest vegetation hit, porosity included (``inf`` for none).

    Arguments as :func:`_cylinders`'s, and the random generator of the porosity; returns an
    array of shape (f * b,).
    """
    n_firings, n_beams = directions.shape[:2]
    t_best = np.full(n_firings * n_beams, np.inf)
    if len(scene.ellipsoid_depth) == 0:
        return t_best
    centre = scene.ellipsoid_centre
    firing, ell = _pairs(
        origins,
        directions,
        centre[:, :2],
        centre[:, :2],
        scene.ellipsoid_axes[:, :2].max(axis=1),
        max_range,
    )
    if len(firing) == 0:
        return t_best
    scale = 1.0 / scene.ellipsoid_axes[ell]
    w = (origins[firing] - centre[ell]) * scale
    d = directions[firing] * scale[:, None, :]
    qa = np.einsum("pbj,pbj->pb", d, d)
    qb = np.einsum("pbj,pj->pb", d, w)
    qc = np.einsum("pj,pj->p", w, w)[:, None] - 1.0
    disc = qb * qb - qa * qc
    root = np.sqrt(np.maximum(disc, 0.0))
    t1 = (root - qb) / qa
    pair, beam = np.nonzero((disc > 0.0) & (t1 > 0.0))
    if len(pair) == 0:
        return t_best
    t0 = np.maximum((-qb[pair, beam] - root[pair, beam]) / qa[pair, beam], 0.0)
    stop = t0 + rng.exponential(1.0, len(pair)) * scene.ellipsoid_depth[ell[pair]]
    keep = stop < t1[pair, beam]
    np.minimum.at(t_best, firing[pair[keep]] * n_beams + beam[keep], stop[keep])
    return t_best


def _cast(
    scene: Scene,
    origins: np.ndarray,
    directions: np.ndarray,
    rng: np.random.Generator,
    max_range: float,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`cast_rays` of firings: origins (f, 3), directions (f, b, 3); flat results."""
    n_beams = directions.shape[1]
    o = np.repeat(origins, n_beams, axis=0)
    d = directions.reshape(-1, 3)
    t_cyl, label_cyl = _cylinders(scene, origins, directions, max_range)
    t_ground = _ground(scene, o, d, max_range)
    t_veg = _ellipsoids(scene, origins, directions, rng, max_range)
    candidates = np.stack([t_ground, _boxes(scene, o, d), t_cyl, t_veg])
    nearest = candidates.argmin(axis=0)
    t = candidates[nearest, np.arange(len(o))]
    labels = np.choose(nearest, [GROUND, FACADE, label_cyl, VEGETATION]).astype(np.int64)
    miss = ~(t <= max_range)
    return np.where(miss, np.inf, t), np.where(miss, -1, labels)


def cast_rays(
    scene: Scene,
    origins: np.ndarray,
    directions: np.ndarray,
    rng: np.random.Generator,
    max_range: float = MAX_RANGE,
) -> tuple[np.ndarray, np.ndarray]:
    """The nearest hit of each ray: its range and its class.

    Args:
        scene: The scene.
        origins: Ray origins, shape (r, 3).
        directions: Unit directions, shape (r, 3).
        rng: The random generator (the crowns' porosity).
        max_range: Metres; farther hits count as misses.

    Returns:
        ``(t, labels)``: the ranges (``inf`` for a miss), shape (r,) float64, and the classes
        (-1 for a miss), shape (r,) int64.
    """
    o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 1, 3)
    return _cast(scene, o, d, rng, max_range)


def scan(
    scene: Scene,
    n_points: int,
    rng: np.random.Generator,
    *,
    max_range: float = MAX_RANGE,
    range_noise: float = RANGE_NOISE,
) -> tuple[np.ndarray, np.ndarray]:
    """Scan ``scene`` until ``n_points`` returns are collected.

    Batches of ``CHUNK_FIRINGS`` firings are shot until there are at least ``n_points`` hits,
    then the hits are truncated to exactly ``n_points`` in the order they were shot.

    Args:
        scene: The scene to scan.
        n_points: How many points (a positive int, e.g. 20000).
        rng: The random generator (firings, porosity, noise); the same state gives the same
            scan.
        max_range: Metres (positive, e.g. 40.0).
        range_noise: Standard deviation of the range noise (non-negative metres, e.g. 0.025).

    Returns:
        ``(points, labels)``: positions, shape (n_points, 3) float32, and classes (indices
        into :data:`~dagger_gym.envs.pointcloud.scene.CLASSES`), shape (n_points,) int64.

    Raises:
        ValueError: An argument is out of range.
        RuntimeError: The scene returned no hits after ``MAX_BATCHES`` batches.
    """
    if isinstance(n_points, bool) or not isinstance(n_points, int | np.integer) or n_points < 1:
        raise ValueError(f"n_points must be a positive int (e.g. 20000), got {n_points!r}.")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(
            f"rng must be a numpy.random.Generator (e.g. numpy.random.default_rng(0)), got {rng!r}."
        )
    if not max_range > 0:
        raise ValueError(f"max_range must be positive metres (e.g. 40.0), got {max_range!r}.")
    if not range_noise >= 0:
        raise ValueError(
            f"range_noise must be non-negative metres (e.g. 0.025), got {range_noise!r}."
        )
    points: list[np.ndarray] = []
    labels: list[np.ndarray] = []
    total = 0
    for _ in range(MAX_BATCHES):
        origins, directions = firing_rays(scene, CHUNK_FIRINGS, rng)
        t, label = _cast(scene, origins, directions, rng, max_range)
        o = np.repeat(origins, directions.shape[1], axis=0)
        d = directions.reshape(-1, 3)
        hit = label >= 0
        r = t[hit] + rng.normal(0.0, range_noise, int(hit.sum()))
        points.append(o[hit] + r[:, None] * d[hit])
        labels.append(label[hit])
        total += len(r)
        if total >= n_points:
            break
    else:
        raise RuntimeError(f"the scene returned {total} hits in {MAX_BATCHES} batches.")
    return (
        np.concatenate(points)[:n_points].astype(np.float32),
        np.concatenate(labels)[:n_points].astype(np.int64),
    )
