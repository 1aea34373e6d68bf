"""A Gymnasium env for a finite MDP given by its tables (what RiverSwim and GridWorld share).

The dynamics are the tables themselves: ``transition_matrix[s, a, s']`` and the cost of each
transition ``transition_cost[s, a, s']`` (a reward is minus a cost). The tables describe the
*continuing* chain the optimal values refer to: where an episode terminates, the terminal
state's row is the reset distribution, so that a learner which treats a reset as the terminal
state's transition (as :class:`~dagger_gym.trainers.sysid.optimistic.OptimisticSysID` does) learns
exactly this chain.
"""

from __future__ import annotations

import copy
from functools import cached_property
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from dagger_gym.control.mdp import policy_average_cost, relative_value_iteration
from dagger_gym.envs.cloning import GENERATOR_KEY, generator_state, restore_generator_state
from dagger_gym.envs.mdp.render import CELL_PIXELS, CURRENT, TERMINAL, draw_cells

__all__ = ["TabularMDPEnv"]


class TabularMDPEnv(gym.Env[np.int64, int]):
    """A finite MDP with a Discrete observation (the state index) and Discrete actions.

    Observations are ``np.int64`` (as ``Discrete.sample()`` returns), so that they have the
    array methods the trainers' code uses on every observation.

    Each step returns ``reward = -cost`` of the sampled transition and ``info["cost"]``;
    ``expert_action()`` is the average-cost optimal policy's action in the current state. A step
    that enters a terminal state ends the episode (``terminated``); as in every dagger-gym task,
    the next ``step`` raises a ``RuntimeError`` until ``reset`` (the terminal state's row of the
    tables, the reset distribution, is what a reset draws from, not a step).

    Args:
        transition_matrix: ``P[s, a, s']``, (S, A, S), rows summing to 1.
        transition_cost: Cost of each transition, (S, A, S).
        initial_distribution: Distribution of the first state, (S,).
        terminal_states: States whose entry ends the episode (``terminated``).
        layout: (rows, columns) of the cells drawn by ``render``, state ``r * columns + c`` at
            (r, c); default one row.
        render_mode: ``"rgb_array"`` (the cells, the current one dark, terminal ones green,
            each numbered, with a legend; subclasses name cells and add their rules through
            :meth:`render_labels` and :meth:`render_notes`), ``"ansi"`` (the state as text) or
            None.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "ansi"], "render_fps": 4}
    cell_pixels = CELL_PIXELS
    task_metric_keys: tuple[str, ...] = ()
    """Empty: the episodes end by the registered time limit, outside the env, so none ends here."""
    smoke_test_kwargs: ClassVar[dict[str, Any]] = {}
    """Arguments for short episodes that need no external data (the registry-wide tests)."""

    def __init__(
        self,
        transition_matrix: np.ndarray,
        transition_cost: np.ndarray,
        initial_distribution: np.ndarray,
        terminal_states: tuple[int, ...] = (),
        layout: tuple[int, int] | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None; "
                f"got {render_mode!r}."
            )
        self.render_mode = render_mode
        self.transition_matrix = np.asarray(transition_matrix, dtype=np.float64)
        self.transition_cost = np.asarray(transition_cost, dtype=np.float64)
        self.initial_distribution = np.asarray(initial_distribution, dtype=np.float64)
        n_states, n_actions, _ = self.transition_matrix.shape
        self.terminal = np.zeros(n_states, dtype=bool)
        self.terminal[list(terminal_states)] = True
        self.observation_space = gym.spaces.Discrete(n_states)
        self.action_space = gym.spaces.Discrete(n_actions)
        # Cumulative rows make a step one uniform draw and a search, not a Generator.choice.
        self._cumulative = np.cumsum(self.transition_matrix, axis=2)
        self._state: int | None = None
        self._ended = False
        self.layout = layout if layout is not None else (1, n_states)

    @property
    def n_states(self) -> int:
        """Number of states S."""
        return int(self.observation_space.n)

    @property
    def n_actions(self) -> int:
        """Number of actions A."""
        return int(self.action_space.n)

    @cached_property
    def cost_matrix(self) -> np.ndarray:
        """Expected cost of each state-action pair, ``C[s, a] = sum_s' P c``, (S, A)."""
        return np.sum(self.transition_matrix * self.transition_cost, axis=2)

    @cached_property
    def _optimum(self) -> tuple[float, np.ndarray, np.ndarray]:
        return relative_value_iteration(self.transition_matrix, self.cost_matrix, tol=1e-12)

    @property
    def optimal_average_cost(self) -> float:
        """The optimal long-run average cost per step g* (by relative value iteration)."""
        return self._optimum[0]

    @property
    def optimal_bias(self) -> np.ndarray:
        """The optimal relative cost-to-go h* (S,), ``g* + h* = min_a C + P h*``, min 0."""
        return self._optimum[1].copy()

    @property
    def optimal_policy(self) -> np.ndarray:
        """The average-cost optimal action of each state (S,)."""
        return self._optimum[2].copy()

    @cached_property
    def uniform_average_cost(self) -> float:
        """The average cost of the uniformly random policy (a baseline for learners)."""
        chain = self.transition_matrix.mean(axis=1, keepdims=True)
        cost = self.cost_matrix.mean(axis=1, keepdims=True)
        return policy_average_cost(chain, cost, np.zeros(self.n_states, dtype=np.int64))

    @property
    def state(self) -> int:
        """The current state index.

        Raises:
            RuntimeError: Before the first reset.
        """
        if self._state is None:
            raise RuntimeError("The env has no state yet: call reset() first.")
        return self._state

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.int64, dict[str, Any]]:
        """Draw the first state from ``initial_distribution``.

        Args:
            seed: Seeds ``np_random``.
            options: ``{"state": s}`` starts in state ``s``.

        Returns:
            The state index and an empty info dict.

        Raises:
            ValueError: For an unknown option or a state out of range.
        """
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"state"}
        if unknown:
            raise ValueError(f"Unknown reset option(s) {sorted(unknown)}; the only one is state.")
        if "state" in options:
            state = int(options["state"])
            if not 0 <= state < self.n_states:
                raise ValueError(f"options['state'] must be in [0, {self.n_states}); got {state}.")
        else:
            state = int(self.np_random.choice(self.n_states, p=self.initial_distribution))
        self._state = state
        self._ended = False
        return np.int64(state), {}

    def step(self, action: int) -> tuple[np.int64, float, bool, bool, dict[str, Any]]:
        """Sample the next state from ``transition_matrix[state, action]``.

        Raises:
            RuntimeError: Before the first reset, or after the episode terminated.
            ValueError: For an action outside the action space.
        """
        state = self.state
        if self._ended:
            raise RuntimeError(
                "step() needs an episode in progress: the episode terminated (a terminal state "
                "was entered); call reset() first, and again after each episode's end."
            )
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an int in [0, {self.n_actions}); got {action!r}.")
        row = self._cumulative[state, int(action)]
        next_state = min(
            int(np.searchsorted(row, self.np_random.random(), side="right")), len(row) - 1
        )
        cost = float(self.transition_cost[state, int(action), next_state])
        self._state = next_state
        terminated = bool(self.terminal[next_state])
        self._ended = terminated
        return np.int64(next_state), -cost, terminated, False, {"cost": cost}

    def expert_action(self) -> int:
        """The average-cost optimal policy's action in the current state (privileged expert)."""
        return int(self._optimum[2][self.state])

    def render(self) -> np.ndarray | str | None:
        """The cells as an RGB image (``"rgb_array"``), the state as text (``"ansi"``), or None."""
        if self.render_mode == "ansi":
            return f"state {self._state}\n"
        if self.render_mode != "rgb_array":
            return None
        legend = [(CURRENT, "current state")]
        if self.terminal.any():
            legend.append((TERMINAL, "terminal"))
        return draw_cells(
            self.layout, self.terminal, self._state, self.cell_pixels,
            self.render_labels(), legend, self.render_notes(),
        )  # fmt: skip

    def render_labels(self) -> dict[int, str]:
        """Words written in some cells of the ``rgb_array`` frame (state: word); none here."""
        return {}

    def render_notes(self) -> list[str]:
        """Lines under the ``rgb_array`` frame's legend (the MDP's rules); none here."""
        return []

    def get_state(self) -> dict[str, Any]:
        """A snapshot of the state and the random generator, for :meth:`set_state`."""
        return copy.deepcopy(
            {
                "state": self._state,
                "ended": self._ended,
                GENERATOR_KEY: generator_state(self.np_random),
            }
        )

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a snapshot from :meth:`get_state` (of this env or one built the same way).

        Raises:
            ValueError: If the snapshot does not fit this env.
        """
        if not isinstance(state, dict) or set(state) != {"state", "ended", GENERATOR_KEY}:
            raise ValueError("set_state() takes a dict returned by get_state() of this env.")
        value = state["state"]
        if value is not None and not 0 <= int(value) < self.n_states:
            raise ValueError(f"The snapshot's state {value} is not in [0, {self.n_states}).")
        restore_generator_state(self.np_random, state[GENERATOR_KEY])
        self._state = None if value is None else int(value)
        self._ended = bool(state["ended"])
