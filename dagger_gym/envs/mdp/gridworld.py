"""A small slippery grid world with a goal, whose optimal values value iteration knows."""

from __future__ import annotations

import numpy as np

from dagger_gym.envs.mdp.tabular import TabularMDPEnv

__all__ = ["DOWN", "LEFT", "MOVES", "RIGHT", "UP", "GridWorldEnv", "gridworld_tables"]

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
MOVES = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)])
"""(row, column) displacement of each action."""


def _check_arguments(rows: int, columns: int, slip: float) -> None:
    for name, value in (("rows", rows), ("columns", columns)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be a positive int; got {value!r}.")
    if rows * columns < 2:
        raise ValueError("The grid needs at least 2 cells (a start and a goal).")
    if isinstance(slip, (bool, np.bool_)) or not isinstance(slip, (int, float, np.number)):
        raise ValueError(f"slip must be a probability in [0, 1]; got {slip!r}.")
    if not 0.0 <= slip <= 1.0:
        raise ValueError(f"slip must be a probability in [0, 1]; got {slip!r}.")


def gridworld_tables(
    rows: int = 4, columns: int = 4, slip: float = 0.2
) -> tuple[np.ndarray, np.ndarray]:
    """Transition matrix (S, 4, S) and transition costs (S, 4, S) of the grid world.

    State ``r * columns + c`` is cell (r, c); the start is cell (0, 0), the goal the last cell.
    An action moves one cell in its direction with probability ``1 - slip`` and in each of the
    two perpendicular directions with probability ``slip / 2``; a move off the grid stays put.
    Each move costs 1. The goal's row is the reset (back to the start, cost 0), so that the
    tables are the continuing chain of repeated trips.

    Raises:
        ValueError: For a grid of fewer than 2 cells or a slip outside [0, 1].
    """
    _check_arguments(rows, columns, slip)
    n_states = rows * columns
    goal = n_states - 1
    P = np.zeros((n_states, 4, n_states))
    for state in range(goal):
        row, column = divmod(state, columns)
        for action in range(4):
            perpendicular = ((action + 1) % 4, (action + 3) % 4)
            for move, probability in (
                (action, 1.0 - slip),
                *((m, slip / 2) for m in perpendicular),
            ):
                r = min(max(row + MOVES[move, 0], 0), rows - 1)
                c = min(max(column + MOVES[move, 1], 0), columns - 1)
                P[state, action, r * columns + c] += probability
    P[goal, :, 0] = 1.0
    cost = np.ones_like(P)
    cost[goal] = 0.0
    return P, cost


class GridWorldEnv(TabularMDPEnv):
    """Walk to the far corner of a slippery grid, paying 1 per move.

    ## Description

    A ``rows`` x ``columns`` grid: start in the top-left cell, reach the bottom-right goal.
    Moves slip sideways with probability ``slip``, so the shortest path is not always the
    best: along a wall a slip costs nothing but a step. Value iteration gives the optimal
    policy and values (``optimal_policy``, ``optimal_steps_to_goal``).

    ## Action Space

    ``Discrete(4)``: 0 up, 1 right, 2 down, 3 left.

    ## Observation Space

    ``Discrete(rows * columns)``: the cell index ``row * columns + column``.

    ## Rewards

    Costs are minimised; ``reward = -cost`` and ``info["cost"]``: 1 per move. As a continuing
    chain (the goal's every action is the reset, cost 0) the average cost of a policy is
    ``E[T] / (E[T] + 1)`` for its expected number of moves T from the start to the goal, so
    the average-cost optimum (``optimal_average_cost``) is the shortest expected trip.

    ## Starting State

    Cell (0, 0).

    ## Episode End

    Terminates on entering the goal (a further ``step`` raises a ``RuntimeError``: call
    ``reset()``); the registered id truncates after 100 steps.

    ## Arguments

    - ``rows`` (4), ``columns`` (4): the grid's size.
    - ``slip`` (0.2): probability of moving perpendicular to the chosen direction.
    - ``render_mode``: ``"rgb_array"`` (the grid, the agent's cell dark, the goal green, the
      cells numbered, with a legend and the rules), ``"ansi"`` or None.

    ``transition_matrix``, ``cost_matrix``, ``expert_action()`` (the optimal action) and
    ``get_state()`` / ``set_state()`` as for every tabular env.

    ## Version History

    - v0: Initial version.
    """

    def __init__(
        self, rows: int = 4, columns: int = 4, slip: float = 0.2, render_mode: str | None = None
    ) -> None:
        P, cost = gridworld_tables(rows, columns, slip)
        start = np.zeros(rows * columns)
        start[0] = 1.0
        goal = (rows * columns - 1,)
        super().__init__(P, cost, start, goal, (rows, columns), render_mode)
        self.rows, self.columns, self.slip = rows, columns, slip
        self.goal = rows * columns - 1

    def render_labels(self) -> dict[int, str]:
        """The start and the goal, named in the frame."""
        return {0: "start", self.goal: "goal"}

    def render_notes(self) -> list[str]:
        """The rules, under the frame's legend."""
        return [f"moves slip sideways with p = {self.slip:g}", "each move costs 1"]

    def steps_to_goal(self, policy: np.ndarray) -> np.ndarray:
        """Expected number of moves from each cell to the goal under ``policy`` (S,), 0 at the goal.

        Solves ``T = 1 + P_pi T`` on the non-goal cells (inf where the goal is never reached).
        """
        policy = np.asarray(policy, dtype=np.int64)
        cells = np.arange(self.goal)
        chain = self.transition_matrix[cells, policy[cells]][:, cells]
        steps = np.zeros(self.n_states)
        try:
            steps[cells] = np.linalg.solve(np.eye(self.goal) - chain, np.ones(self.goal))
        except np.linalg.LinAlgError:
            steps[cells] = np.inf
        return steps

    @property
    def optimal_steps_to_goal(self) -> np.ndarray:
        """The optimal policy's expected number of moves from each cell to the goal (S,)."""
        return self.steps_to_goal(self.optimal_policy)
