"""Maximum-margin planning in a given tabular model (Ratliff, Bagnell & Zinkevich 2006; §5.3).

Find a cost ``c_w(s, a) = w . f(s, a)`` under which the demonstrations are optimal by a margin:
minimise

    l2 / 2 ||w||^2 + w . F_demo - min_pi [ w . F_pi - l . mu_pi ]

where ``F`` are feature counts, ``mu_pi`` the policy's state-action visitation over the horizon
and ``l(s, a)`` the margin loss, ``margin`` on every pair the demonstrations never take (a plan
that leaves their path must be cheaper by that much to be preferred). The inner minimum is
planning with the loss-augmented cost ``c_w - l`` (finite-horizon value iteration); the
objective is convex and its subgradient ``l2 w + F_demo - F_pi*`` is taken with step
``learning_rate / sqrt(k)``, keeping the best iterate.
"""

from __future__ import annotations

import numpy as np

from dagger_gym.control.mdp import value_iteration
from dagger_gym.ioc.maxent import (
    IOCProblem,
    IOCResult,
    expected_counts,
    prepare_problems,
    visitation,
)

__all__ = ["max_margin_planning", "max_margin_planning_problems", "optimal_policy", "value_plan"]


def optimal_policy(
    P: np.ndarray, cost: np.ndarray, horizon: int, terminal: np.ndarray | None = None
) -> np.ndarray:
    """The optimal finite-horizon policy of ``cost`` (S, A) as one-hot rows (H, S, A).

    ``terminal`` is a known cost of ending in each state (S,), V[H] (default 0).
    """
    return value_plan(P, cost, horizon, terminal)[1]


def value_plan(
    P: np.ndarray, cost: np.ndarray, horizon: int, terminal: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Finite-horizon value iteration with a terminal cost.

    Returns:
        ``(V (H + 1, S), policy)``, the policy one-hot (H, S, A), ties to the lowest action.
    """
    if terminal is None:
        V, actions = value_iteration(P, cost, horizon=horizon)
    else:
        V = np.zeros((horizon + 1, cost.shape[0]))
        V[horizon] = terminal
        actions = np.empty((horizon, cost.shape[0]), dtype=np.int64)
        for t in range(horizon - 1, -1, -1):
            Q = cost + P @ V[t + 1]
            V[t], actions[t] = Q.min(axis=1), Q.argmin(axis=1)
    policy = np.zeros((horizon, *cost.shape))
    np.put_along_axis(policy, actions[..., None], 1.0, axis=2)
    return V, policy


def max_margin_planning(
    P: np.ndarray,
    features: np.ndarray,
    states: np.ndarray,
    actions: np.ndarray,
    l2: float = 1e-2,
    margin: float = 1.0,
    steps: int = 300,
    learning_rate: float = 1.0,
    initial_weights: np.ndarray | None = None,
    terminal: np.ndarray | None = None,
) -> IOCResult:
    """Max-margin planning by subgradient descent (module docstring), in one model.

    :func:`max_margin_planning_problems` shares w across several (maps).

    Args:
        P: The model (S, A, S).
        features: f(s, a) (S, A, K).
        states: (N, H) the demonstrations' states.
        actions: (N, H) their actions.
        l2: The regulariser's weight (the margin's scale against ||w||).
        margin: The loss on a state-action pair the demonstrations never take.
        steps: Subgradient steps.
        learning_rate: The first step's size (then divided by sqrt(k)).
        initial_weights: Where to start (default 0).
        terminal: A known terminal cost per state (S,).

    Returns:
        The best weights found, the optimal policy of their cost (one-hot), the feature
        matching error of that policy, the objective and the steps taken.

    Raises:
        ValueError: For inconsistent shapes or a model whose rows are not distributions.
    """
    problem = IOCProblem(P, features, states, actions, terminal)
    return max_margin_planning_problems(
        [problem], l2, margin, steps, learning_rate, initial_weights
    )[0]


def max_margin_planning_problems(
    problems: list[IOCProblem],
    l2: float = 1e-2,
    margin: float = 1.0,
    steps: int = 300,
    learning_rate: float = 1.0,
    initial_weights: np.ndarray | None = None,
) -> list[IOCResult]:
    """:func:`max_margin_planning` with one w shared by several models (maps, sites).

    The objectives, each weighted by its share of the demonstrations, are summed.

    Returns:
        One result per problem (the same weights; its own plan and feature error).
    """
    checked, shares, counts = prepare_problems(problems)
    losses = []
    for p in checked:
        taken = np.zeros(p.features.shape[:2], dtype=bool)
        taken[p.states, p.actions] = True
        losses.append(np.where(taken, 0.0, float(margin)))
    n_features = checked[0].features.shape[2]
    w = np.zeros(n_features) if initial_weights is None else np.array(initial_weights, float)
    best_w, best_objective = w.copy(), np.inf
    for k in range(1, steps + 1):
        objective, gradient = 0.5 * l2 * float(w @ w), l2 * w
        for share, p, (target, start), loss in zip(shares, checked, counts, losses, strict=True):
            cost = p.features @ w - loss
            plan = optimal_policy(p.P, cost, p.states.shape[1], p.terminal)
            mu = visitation(p.P, plan, start)
            value = float(np.sum(cost * mu)) + _terminal_value(p.P, plan, start, p.terminal)
            objective += share * (float(w @ target) - value)
            gradient = gradient + share * (target - np.einsum("sa,sak->k", mu, p.features))
        if objective < best_objective:
            best_w, best_objective = w.copy(), objective
        w = w - learning_rate / np.sqrt(k) * gradient
    results = []
    for p, (target, start) in zip(checked, counts, strict=True):
        policy = optimal_policy(p.P, p.features @ best_w, p.states.shape[1], p.terminal)
        error = float(np.linalg.norm(expected_counts(p.P, policy, p.features, start) - target))
        results.append(IOCResult(best_w, policy, error, best_objective, steps))
    return results


def _terminal_value(
    P: np.ndarray, policy: np.ndarray, start: np.ndarray, terminal: np.ndarray | None
) -> float:
    """The expected terminal cost of a policy from ``start`` (0 without one)."""
    if terminal is None:
        return 0.0
    visits = np.asarray(start, dtype=np.float64)
    for t in range(len(policy)):
        visits = np.einsum("sa,sat->t", visits[:, None] * policy[t], P)
    return float(visits @ terminal)
