"""The rover's maps and physics: terrains seen from above, rocks, and how a move turns out.

A map is a ``height x width`` grid drawn from a seed: five terrain types from smooth random
fields (each cell takes the terrain whose field is highest there; packed soil is favoured, so
it is the commonest), ``n_rocks`` rocks of three types on cells other than the start and the
goal, the start in the left column and the goal in the right one. Everything a map shows is
visible from orbit; what is not is the physics and the science:

- **Physics** (:data:`OUTCOME_PROBABILITIES`, the same on every map): a move succeeds with a
  probability that depends on the terrain of the cell it leaves, else it slips to one side
  (left or right of the intended direction, equally) or stalls (the rover stays). A move into
  the map's edge stays. The goal is absorbing.
- **Cost** (:data:`TRUE_WEIGHTS`): a step costs ``w . f(s, a)`` with ``f`` the one-hot terrain of
  the cell it leaves (time and energy) and the one-hot type of the rock on it (a negative cost:
  the science of passing it); every step off the goal costs at least 0.1, so the best plan
  reaches the goal, detouring by valuable rocks when they are worth the terrain.

:func:`transition_matrix` builds the tabular model ``P[s, a, s']`` of a map from any
per-terrain outcome probabilities: the true ones (the oracle's model), or a learner's.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

__all__ = [
    "ACTIONS",
    "N_FEATURES",
    "OUTCOMES",
    "OUTCOME_PROBABILITIES",
    "ROCKS",
    "TERRAINS",
    "TRUE_WEIGHTS",
    "RoverMap",
    "make_map",
    "transition_matrix",
]

TERRAINS = ("packed soil", "sand", "gravel", "bedrock", "ice")
ROCKS = ("basalt", "sulfate", "clay")
ACTIONS = ("north", "east", "south", "west")
OUTCOMES = ("as intended", "slip left", "slip right", "stall")
N_FEATURES = len(TERRAINS) + len(ROCKS)
"""``f(s, a)``: the terrain of s (one-hot), then the type of its rock (one-hot, or zeros)."""
OUTCOME_PROBABILITIES = np.array(
    [
        [0.95, 0.02, 0.02, 0.01],  # packed soil
        [0.60, 0.05, 0.05, 0.30],  # sand: often stalls
        [0.85, 0.05, 0.05, 0.05],  # gravel
        [0.75, 0.10, 0.10, 0.05],  # bedrock
        [0.50, 0.22, 0.22, 0.06],  # ice: often slips
    ]
)
"""P(outcome | terrain of the cell left), the same for every action and map (unknown to a
learner)."""
TRUE_WEIGHTS = np.array([1.0, 2.5, 1.5, 3.5, 2.0, -0.6, -0.9, -0.3])
"""The cost's weights: per terrain (time and energy), then per rock type (science, negative)."""
_MOVES = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)])  # (row, column) of north, east, south, west
_TERRAIN_BIAS = np.array([0.35, 0.0, 0.1, 0.0, 0.0])


@dataclass(frozen=True, eq=False)
class RoverMap:
    """One map (arrays read-only).

    Attributes:
        height: Rows.
        width: Columns.
        terrain: ``(S,)`` terrain index of each cell (cell ``r * width + c``).
        rocks: ``(S,)`` rock type of each cell, -1 where there is none.
        start: The start cell.
        goal: The goal cell (absorbing).
        features: ``(S, A, K)`` f(s, a); zero at the goal.
        destinations: ``(S, A, O)`` the cell each outcome of each move leads to.
    """

    height: int
    width: int
    terrain: np.ndarray
    rocks: np.ndarray
    start: int
    goal: int
    features: np.ndarray
    destinations: np.ndarray

    @property
    def n_states(self) -> int:
        """S, the cells."""
        return self.height * self.width


def _fields(rng: np.random.Generator, height: int, width: int) -> np.ndarray:
    rows, columns = np.mgrid[0:height, 0:width]
    fields = np.zeros((len(TERRAINS), height, width))
    for k in range(len(TERRAINS)):
        for _ in range(3):
            r, c = rng.uniform(0, height), rng.uniform(0, width)
            scale = rng.uniform(1.5, 3.5)
            fields[k] += np.exp(-((rows - r) ** 2 + (columns - c) ** 2) / (2 * scale**2))
    return fields + _TERRAIN_BIAS[:, None, None] + rng.normal(0.0, 0.05, fields.shape)


@functools.lru_cache(maxsize=256)
def make_map(seed: int, height: int = 10, width: int = 10, n_rocks: int = 8) -> RoverMap:
    """The map of ``seed`` (cached: maps drawn alike share their arrays).

    Raises:
        ValueError: For a grid under 3 x 3 or more rocks than free cells.
    """
    if height < 3 or width < 3:
        raise ValueError(f"a rover map is at least 3 x 3 cells, got {height} x {width}.")
    if not 0 <= n_rocks <= height * width - 2:
        raise ValueError(f"n_rocks must be in [0, {height * width - 2}], got {n_rocks}.")
    rng = np.random.default_rng(seed)
    terrain = np.argmax(_fields(rng, height, width), axis=0).ravel()
    start = int(rng.integers(height)) * width
    goal = int(rng.integers(height)) * width + width - 1
    free = np.setdiff1d(np.arange(height * width), [start, goal])
    rocks = np.full(height * width, -1)
    rocks[rng.choice(free, size=n_rocks, replace=False)] = rng.integers(len(ROCKS), size=n_rocks)
    features = np.zeros((height * width, len(ACTIONS), N_FEATURES))
    features[np.arange(height * width), :, terrain] = 1.0
    has_rock = rocks >= 0
    features[np.flatnonzero(has_rock), :, len(TERRAINS) + rocks[has_rock]] = 1.0
    features[goal] = 0.0
    destinations = _outcome_cells(height, width)
    for array in (terrain, rocks, features, destinations):
        array.setflags(write=False)
    return RoverMap(height, width, terrain, rocks, start, goal, features, destinations)


def _neighbours(height: int, width: int) -> np.ndarray:
    """``(S, A)`` the cell each move leads to (itself at the edge)."""
    rows, columns = np.divmod(np.arange(height * width), width)
    r = np.clip(rows[:, None] + _MOVES[None, :, 0], 0, height - 1)
    c = np.clip(columns[:, None] + _MOVES[None, :, 1], 0, width - 1)
    return r * width + c


def _outcome_cells(height: int, width: int) -> np.ndarray:
    """``(S, A, O)``: the cell each outcome of each move leads to."""
    step = _neighbours(height, width)
    cells = np.arange(height * width)
    left, right = np.roll(np.arange(4), 1), np.roll(np.arange(4), -1)  # west of north, ...
    return np.stack([step, step[:, left], step[:, right], np.repeat(cells[:, None], 4, 1)], 2)


def transition_matrix(rover_map: RoverMap, outcome_probabilities: np.ndarray) -> np.ndarray:
    """``P[s, a, s']`` of a map under per-terrain outcome probabilities.

    Args:
        rover_map: The map.
        outcome_probabilities: ``(T, O)`` (the same for every action) or ``(T, A, O)``,
            each row a distribution over :data:`OUTCOMES`.

    Raises:
        ValueError: For probabilities of another shape or rows that are not distributions.
    """
    probabilities = np.asarray(outcome_probabilities, dtype=np.float64)
    if probabilities.shape == (len(TERRAINS), len(OUTCOMES)):
        probabilities = np.repeat(probabilities[:, None], len(ACTIONS), axis=1)
    if probabilities.shape != (len(TERRAINS), len(ACTIONS), len(OUTCOMES)):
        raise ValueError(
            f"outcome_probabilities must be ({len(TERRAINS)}, {len(OUTCOMES)}) or "
            f"({len(TERRAINS)}, {len(ACTIONS)}, {len(OUTCOMES)}), got {probabilities.shape}."
        )
    if np.any(probabilities < 0) or not np.allclose(probabilities.sum(axis=-1), 1.0):
        raise ValueError("each terrain's outcome probabilities must be a distribution.")
    S = rover_map.n_states
    destinations = rover_map.destinations
    per_cell = probabilities[rover_map.terrain]  # (S, A, O)
    P = np.zeros((S, len(ACTIONS), S))
    rows = np.repeat(np.arange(S), len(ACTIONS) * len(OUTCOMES))
    actions = np.tile(np.repeat(np.arange(len(ACTIONS)), len(OUTCOMES)), S)
    np.add.at(P, (rows, actions, destinations.ravel()), per_cell.ravel())
    P[rover_map.goal] = 0.0
    P[rover_map.goal, :, rover_map.goal] = 1.0
    return P
