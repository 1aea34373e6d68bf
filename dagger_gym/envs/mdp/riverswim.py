"""RiverSwim (Strehl & Littman 2008), the standard hard-exploration chain (reference §5.1)."""

from __future__ import annotations

import numpy as np

from dagger_gym.envs.mdp.tabular import TabularMDPEnv

__all__ = ["LEFT", "RIGHT", "RiverSwimEnv", "riverswim_tables"]

LEFT, RIGHT = 0, 1

SMALL_REWARD = 5.0 / 10_000.0
"""Strehl & Littman's reward of 5 at the river bank, scaled by their large reward 10,000."""


def riverswim_tables(n_states: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """RiverSwim's transition matrix (S, 2, S) and transition costs (S, 2, S).

    Swimming left (with the current) always succeeds; swimming right succeeds with probability
    0.3 (0.6 stay, 0.1 drift back; 0.7 stay at the bank, 0.7 drift back at the far end).
    Staying at the far end while swimming right costs -1 (reward 10,000 / 10,000); swimming
    left at the bank costs -0.0005 (reward 5 / 10,000); every other transition costs 0.

    Raises:
        ValueError: If ``n_states < 2``.
    """
    if isinstance(n_states, bool) or not isinstance(n_states, (int, np.integer)) or n_states < 2:
        raise ValueError(f"n_states must be an int >= 2; got {n_states!r}.")
    last = n_states - 1
    P = np.zeros((n_states, 2, n_states))
    for s in range(n_states):
        P[s, LEFT, max(s - 1, 0)] = 1.0
        if s == 0:
            P[s, RIGHT, 0], P[s, RIGHT, 1] = 0.7, 0.3
        elif s == last:
            P[s, RIGHT, s - 1], P[s, RIGHT, s] = 0.7, 0.3
        else:
            P[s, RIGHT, s - 1], P[s, RIGHT, s], P[s, RIGHT, s + 1] = 0.1, 0.6, 0.3
    cost = np.zeros_like(P)
    cost[0, LEFT, 0] = -SMALL_REWARD
    cost[last, RIGHT, last] = -1.0
    return P, cost


class RiverSwimEnv(TabularMDPEnv):
    """Swim up a river to a large reward, or stay on the bank for a small one.

    ## Description

    RiverSwim of Strehl & Littman (2008, "An analysis of model-based interval estimation for
    Markov decision processes"): a chain of ``n_states`` states along a river. Swimming left,
    with the current, always works and at the bank (state 0) earns a small reward; swimming
    right, against it, usually fails, but the far end (state S - 1) pays a reward 2,000 times
    larger. A learner that does not explore settles on the bank; the optimal policy swims
    right everywhere. It is the test of optimistic exploration (reference §5.1, UCRL2).

    ## Action Space

    ``Discrete(2)``: 0 swim left (``LEFT``), 1 swim right (``RIGHT``).

    ## Observation Space

    ``Discrete(n_states)``: the state index, 0 at the bank.

    ## Rewards

    Costs are minimised; ``reward = -cost`` and ``info["cost"]``. Strehl & Littman's rewards
    divided by 10,000: cost -1 for staying at the far end while swimming right, -0.0005 for
    swimming left at the bank, 0 otherwise (:func:`riverswim_tables`). ``cost_matrix`` holds
    the expected costs, ``optimal_average_cost`` (about -0.067 for 6 states; the bank policy
    earns -0.0005) the optimum, ``uniform_average_cost`` the random policy's.

    ## Starting State

    One of the two states nearest the bank (0 or 1), uniformly.

    ## Episode End

    RiverSwim is a continuing task: it never terminates; the registered id truncates after
    1,000 steps.

    ## Arguments

    - ``n_states`` (6): the length of the chain.
    - ``render_mode``: ``"rgb_array"`` (the chain of cells, the current one dark, numbered,
      the bank and the far end named, with a legend and the rules), ``"ansi"`` or None.

    ``env.unwrapped.transition_matrix`` (S, 2, S), ``cost_matrix`` (S, 2), ``optimal_bias``,
    ``optimal_policy``; ``expert_action()`` is the optimal policy's action (always right);
    ``get_state()`` / ``set_state()`` clone the state and the random generator.

    ## Version History

    - v0: Initial version.
    """

    def __init__(self, n_states: int = 6, render_mode: str | None = None) -> None:
        P, cost = riverswim_tables(n_states)
        start = np.zeros(n_states)
        start[:2] = 0.5
        super().__init__(P, cost, start, render_mode=render_mode)

    def render_labels(self) -> dict[int, str]:
        """The bank and the far end, named in the frame."""
        return {0: "bank", self.n_states - 1: "far end"}

    def render_notes(self) -> list[str]:
        """The rules, under the frame's legend."""
        return [
            "left (with the current) always works: +0.0005 at the bank",
            "right: 30% on (60% stay, 10% back): +1 at the far end",
        ]
