"""``DaggerGym/Rover-v0``: a planetary rover on overhead maps (reference §5.3's motivation).

Scientists teleoperate a rover at one site; it must carry their behaviour to a new site where
the terrain's dynamics and the rocks' science value are unknown, seen only from orbit. The maps
and physics are :mod:`~dagger_gym.envs.rover.maps`'; this module is the Gymnasium view.
"""

from __future__ import annotations

import copy
from typing import Any, ClassVar, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dagger_gym.envs.cloning import GENERATOR_KEY, generator_state, restore_generator_state
from dagger_gym.envs.rover.maps import (
    ACTIONS,
    OUTCOME_PROBABILITIES,
    OUTCOMES,
    ROCKS,
    TERRAINS,
    TRUE_WEIGHTS,
    RoverMap,
    make_map,
    transition_matrix,
)
from dagger_gym.info_keys import TASK_METRICS_KEY
from dagger_gym.ioc import value_plan

__all__ = ["MISSED_GOAL_COST", "SPLITS", "Demonstration", "RoverEnv"]

SPLITS = {"train": 0, "test": 1_000_000}
"""The first map seed of each split: training sites and new sites never share a map."""
MISSED_GOAL_COST = 50.0
"""What ending the horizon off the goal costs (in ``info["cost"]`` of the last step)."""
_VIEW = np.array([(0, 0), (-1, 0), (0, 1), (1, 0), (0, -1)])  # the cell, then its neighbours


class Demonstration(NamedTuple):
    """One expert run on a map of its split, padded to the horizon at the goal.

    Attributes:
        map_index: The map's index in its split.
        states: The cells, one per step of the horizon (H,).
        actions: The actions (0 once the goal is reached).
        outcomes: How each move turned out (an index of ``OUTCOMES``; -1 once at the goal).
    """

    map_index: int
    states: np.ndarray
    actions: np.ndarray
    outcomes: np.ndarray


class RoverEnv(gym.Env[np.ndarray, np.int64]):
    """Drive a rover to its goal across terrain whose dynamics and science value are unknown.

    ## Description

    A ``height x width`` map (10 x 10) drawn from a seed: five terrains seen from above
    (packed soil, sand, gravel, bedrock, ice), ``n_rocks`` rocks of three types, a start in
    the left column, a goal in the right one. A move succeeds with a terrain-dependent
    probability, else slips sideways or stalls (:data:`~dagger_gym.envs.rover.maps.
    OUTCOME_PROBABILITIES`); a step costs ``w . f(s, a)``, the terrain's time and energy minus
    the science of the rock on the cell (:data:`~dagger_gym.envs.rover.maps.TRUE_WEIGHTS`).
    The expert plans in the true model with the true cost (finite-horizon value iteration).

    ## Action Space

    ``Discrete(4)``: north, east, south, west.

    ## Observation Space

    ``Box(0, 1, (42,), float32)``, what an overhead image shows around the rover: the terrain
    (one-hot, 5) and the rock type (one-hot, 3) of its cell and of the four neighbours (north,
    east, south, west; zeros off the map), then the goal's offset (rows, columns) divided by the
    map's size (in [-1, 1]). For tabular planners: ``state`` (the cell), ``map`` (the
    :class:`~dagger_gym.envs.rover.maps.RoverMap`, its ``features`` ``(S, A, K)``),
    ``transition_matrix(outcome_probabilities)`` and ``info["terrain"]``, ``info["outcome"]``.

    ## Rewards

    ``-cost``, ``info["cost"] = w . f(s, a)`` of the cell left; 0 once at the goal; at the
    horizon off the goal, ``MISSED_GOAL_COST`` (50) more (``terminal_cost()``: known to the
    planners, so no plan sits on a rock instead of reaching the goal).

    ## Starting State

    The map's start cell. ``reset(seed=s)`` draws a map among the split's first ``n_maps``;
    ``options={"map": i}`` picks map ``i``.

    ## Episode End

    Terminated at the goal; truncated after ``horizon`` steps (40). ``info["task_metrics"]``:
    ``cost`` (the episode's total), ``reached_goal``, ``expert_cost`` (the expert's expected
    cost from the start on this map, from value iteration) and ``science`` (rock types passed).

    ## Arguments

    ``split`` (``"train"`` or ``"test"``: disjoint map seeds), ``n_maps`` (10), ``height``,
    ``width``, ``n_rocks`` (8), ``horizon`` (40), ``render_mode`` (``"rgb_array"``).

    ## Version History

    - v0: Initial version.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 4}
    task_metric_keys: tuple[str, ...] = ("cost", "reached_goal", "expert_cost", "science")
    smoke_test_kwargs: ClassVar[dict[str, Any]] = {}

    def __init__(
        self,
        split: str = "train",
        n_maps: int = 10,
        height: int = 10,
        width: int = 10,
        n_rocks: int = 8,
        horizon: int = 40,
        render_mode: str | None = None,
    ) -> None:
        """Create the env; see the class docstring's Arguments section."""
        if split not in SPLITS:
            raise ValueError(f"split must be one of {sorted(SPLITS)}, got {split!r}.")
        for name, value in (("n_maps", n_maps), ("horizon", horizon)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}.")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}.")
        self.split, self.n_maps, self.horizon = split, int(n_maps), int(horizon)
        self.height, self.width, self.n_rocks = int(height), int(width), int(n_rocks)
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(len(ACTIONS))
        size = len(_VIEW) * (len(TERRAINS) + len(ROCKS)) + 2
        self.observation_space = spaces.Box(-1.0, 1.0, (size,), np.float32)
        self.map: RoverMap = self.site(0)
        self.map_index, self.state, self.t = 0, self.map.start, 0
        self._done = True
        self._path: list[int] = []
        self._episode_cost = 0.0
        self._science: set[int] = set()
        self._plans: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # the expert's, per map

    # ------------------------------------------------------------------ maps and models
    outcome_model_shape = (len(TERRAINS), len(ACTIONS), len(OUTCOMES))
    """(terrains, actions, outcomes): the shape of a model of the physics a learner may fit."""
    true_weights = TRUE_WEIGHTS
    """The true cost's weights (privileged: for evaluating a learner, as the expert uses it)."""

    def expert_value(self, index: int | None = None) -> float:
        """The expert's expected total cost from the start of the current map (or ``index``)."""
        index = self.map_index if index is None else int(index)
        V, _ = self._expert_plan(index)
        return float(V[0, self.site(index).start])

    def with_split(self, split: str) -> RoverEnv:
        """The same task (sizes, rocks, horizon) on the maps of another split."""
        return RoverEnv(split, self.n_maps, self.height, self.width, self.n_rocks, self.horizon)

    def site(self, index: int) -> RoverMap:
        """Map ``index`` (0 <= index < n_maps) of this env's split."""
        if not 0 <= int(index) < self.n_maps:
            raise ValueError(f"map index must be in [0, {self.n_maps}), got {index!r}.")
        seed = SPLITS[self.split] + int(index)
        return make_map(seed, self.height, self.width, self.n_rocks)

    def transition_matrix(
        self, outcome_probabilities: np.ndarray | None = None, index: int | None = None
    ) -> np.ndarray:
        """``P[s, a, s']`` of the current map (or map ``index``).

        Under the given per-terrain outcome probabilities (default: the true ones, the
        oracle's model).
        """
        probabilities = (
            OUTCOME_PROBABILITIES if outcome_probabilities is None else outcome_probabilities
        )
        rover_map = self.map if index is None else self.site(index)
        return transition_matrix(rover_map, probabilities)

    def terminal_cost(self, index: int | None = None) -> np.ndarray:
        """The known cost of ending the horizon in each cell (S,).

        ``MISSED_GOAL_COST`` off the goal, 0 at it: the mission is to reach it, and the planners
        and IOC solvers take it as known.
        """
        rover_map = self.map if index is None else self.site(index)
        terminal = np.full(rover_map.n_states, MISSED_GOAL_COST)
        terminal[rover_map.goal] = 0.0
        return terminal

    def _expert_plan(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """Value iteration in the true model with the true cost: (V (H + 1, S), policy)."""
        cache = self._plans
        if index not in cache:
            rover_map = self.site(index)
            cost = rover_map.features @ TRUE_WEIGHTS
            V, policy = value_plan(
                self.transition_matrix(index=index), cost, self.horizon, self.terminal_cost(index)
            )
            cache[index] = (V, policy.argmax(axis=2))
        return cache[index]

    # ------------------------------------------------------------------ the episode
    def _observe(self) -> np.ndarray:
        rover_map = self.map
        row, column = divmod(self.state, self.width)
        parts = []
        for dr, dc in _VIEW:
            r, c = row + dr, column + dc
            view = np.zeros(len(TERRAINS) + len(ROCKS))
            if 0 <= r < self.height and 0 <= c < self.width:
                cell = r * self.width + c
                view[rover_map.terrain[cell]] = 1.0
                if rover_map.rocks[cell] >= 0:
                    view[len(TERRAINS) + rover_map.rocks[cell]] = 1.0
            parts.append(view)
        goal_row, goal_column = divmod(rover_map.goal, self.width)
        offset = [(goal_row - row) / self.height, (goal_column - column) / self.width]
        return np.concatenate([*parts, offset]).astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at a map's start cell (drawn among the split's maps, or ``options["map"]``).

        Raises:
            ValueError: For an unknown option or a map index out of range.
        """
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - {"map"})
        if unknown:
            raise ValueError(f"Rover-v0 takes reset option 'map' only, got {unknown}.")
        index = options.get("map")
        self.map_index = int(self.np_random.integers(self.n_maps)) if index is None else int(index)
        self.map = self.site(self.map_index)
        self.state, self.t, self._done = self.map.start, 0, False
        self._path, self._episode_cost, self._science = [self.state], 0.0, set()
        return self._observe(), {"map": self.map_index}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Drive one cell (or slip, or stall).

        Raises:
            RuntimeError: Before reset or after the episode's end.
            ValueError: For an action outside Discrete(4).
        """
        if self._done:
            raise RuntimeError("step() needs an episode in progress: call reset() first.")
        if not self.action_space.contains(action) and not (
            isinstance(action, np.ndarray)
            and action.shape == ()
            and self.action_space.contains(int(action))
        ):
            raise ValueError(f"The action is one of 0..3 ({', '.join(ACTIONS)}), got {action!r}.")
        a = int(action)
        rover_map, s = self.map, self.state
        terrain = int(rover_map.terrain[s])
        cost = float(rover_map.features[s, a] @ TRUE_WEIGHTS)
        outcome = int(self.np_random.choice(len(OUTCOMES), p=OUTCOME_PROBABILITIES[terrain]))
        self.state = int(rover_map.destinations[s, a, outcome])
        if rover_map.rocks[s] >= 0:
            self._science.add(s)
        self.t += 1
        self._path.append(self.state)
        self._episode_cost += cost
        terminated = self.state == rover_map.goal
        truncated = not terminated and self.t >= self.horizon
        if truncated:
            cost += MISSED_GOAL_COST
            self._episode_cost += MISSED_GOAL_COST
        info: dict[str, Any] = {"cost": cost, "terrain": terrain, "outcome": outcome}
        if terminated or truncated:
            self._done = True
            V, _ = self._expert_plan(self.map_index)
            info[TASK_METRICS_KEY] = {
                "cost": self._episode_cost,
                "reached_goal": float(terminated),
                "expert_cost": float(V[0, rover_map.start]),
                "science": float(len(self._science)),
            }
        return self._observe(), -cost, terminated, truncated, info

    def expert_action(self) -> np.int64:
        """The expert's action: the optimal plan of the true model and cost at (t, cell)."""
        _, policy = self._expert_plan(self.map_index)
        return np.int64(policy[min(self.t, self.horizon - 1), self.state])

    def expert_demonstrations(self, n: int, seed: int = 0) -> list[Demonstration]:
        """``n`` expert runs on this split's maps (map ``i % n_maps`` for run i).

        Each is padded to the horizon at the goal (absorbing: its steps cost nothing).

        Raises:
            ValueError: For n < 1.
        """
        if n < 1:
            raise ValueError(f"n must be at least 1, got {n}.")
        env = copy.deepcopy(self)
        env.render_mode = None
        runs = []
        for i in range(n):
            env.reset(seed=seed + i, options={"map": i % self.n_maps})
            states, actions, outcomes = [], [], []
            for _ in range(self.horizon):
                states.append(env.state)
                if env._done:
                    actions.append(0)
                    outcomes.append(-1)
                    continue
                action = int(env.expert_action())
                actions.append(action)
                outcomes.append(env.step(action)[4]["outcome"])
            runs.append(
                Demonstration(
                    i % self.n_maps, np.array(states), np.array(actions), np.array(outcomes)
                )
            )
        return runs

    # ------------------------------------------------------------------ cloning and frames
    def get_state(self) -> dict[str, Any]:
        """A copy of everything that decides the future, for :meth:`set_state`."""
        return {
            "map_index": self.map_index,
            "state": self.state,
            "t": self.t,
            "done": self._done,
            "path": list(self._path),
            "episode_cost": self._episode_cost,
            "science": sorted(self._science),
            GENERATOR_KEY: generator_state(self.np_random),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state`.

        Raises:
            ValueError: If the state does not fit this env.
        """
        keys = {"map_index", "state", "t", "done", "path", "episode_cost", "science", GENERATOR_KEY}
        if not isinstance(state, dict) or set(state) != keys:
            raise ValueError("set_state() takes a dict returned by RoverEnv.get_state().")
        self.map_index = int(state["map_index"])
        self.map = self.site(self.map_index)
        self.state, self.t, self._done = int(state["state"]), int(state["t"]), bool(state["done"])
        self._path = list(state["path"])
        self._episode_cost = float(state["episode_cost"])
        self._science = set(state["science"])
        restore_generator_state(self.np_random, state[GENERATOR_KEY])

    def render(self) -> np.ndarray | None:
        """The map from above with its rocks, the start, the goal and the path so far."""
        if self.render_mode is None:
            return None
        from dagger_gym.envs.rover.render import draw_map

        return draw_map(self.map, self._path, self.t, self.horizon, self._episode_cost)
