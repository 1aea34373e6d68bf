"""Maximum-entropy inverse optimal control in a given tabular model (reference §5.3).

The cost of a state-action pair is linear in its features, ``c_w(s, a) = w . f(s, a)``, and
the demonstrator is taken to be soft-optimal for it (Ziebart, Maas, Bagnell & Dey 2008; the
causal form, Ziebart, Bagnell & Dey 2010): over a horizon H, with the soft (log-sum-exp)
Bellman backup

    Q_t(s, a) = c_w(s, a) + sum_s' P(s, a, s') V_{t+1}(s'),
    V_t(s) = -log sum_a exp(-Q_t(s, a)),   V_H = 0,

it acts with ``pi_t(a | s) = exp(V_t(s) - Q_t(s, a))``. The objective is the dual of maximum
causal entropy, ``w . F_demo - E_{s_0}[V_0(s_0)]`` (the demonstrations' mean feature counts,
their start distribution): the negative log likelihood of the demonstrated actions with each
``E[V_{t+1}(s')]`` replaced by the value at the state reached, equal to it in expectation when
the model is the demonstrations' dynamics. It is convex in w and its gradient is exactly
``F_demo - F_w``, the counts of the demonstrations minus those the soft-optimal policy expects
from the same starts (feature matching: at the optimum they are equal). :func:`maxent_ioc`
minimises it by L-BFGS (scipy). The model ``P`` is given: with unknown dynamics,
:mod:`dagger_gym.trainers` alternates this solver with learning ``P`` (Algorithm 5.4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "IOCProblem",
    "IOCResult",
    "check_features",
    "demonstration_counts",
    "expected_counts",
    "maxent_ioc",
    "maxent_ioc_problems",
    "prepare_problems",
    "soft_value_iteration",
    "visitation",
]


def check_features(P: np.ndarray, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``P`` (S, A, S) and ``features`` (S, A, K) as float arrays, or a ValueError naming them."""
    P = np.asarray(P, dtype=np.float64)
    features = np.asarray(features, dtype=np.float64)
    if P.ndim != 3 or P.shape[0] != P.shape[2]:
        raise ValueError(f"P must be (S, A, S), got shape {P.shape}.")
    if not np.allclose(P.sum(axis=2), 1.0, atol=1e-8) or np.any(P < 0):
        raise ValueError("every row P[s, a] must be a distribution over next states.")
    if features.ndim != 3 or features.shape[:2] != P.shape[:2]:
        raise ValueError(
            f"features must be (S, A, K) with (S, A) = {P.shape[:2]}, got {features.shape}."
        )
    return P, features


def soft_value_iteration(
    P: np.ndarray, cost: np.ndarray, horizon: int, terminal: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The soft Bellman backup over a finite horizon (module docstring).

    Args:
        P: Transitions (S, A, S).
        cost: ``c(s, a)`` (S, A).
        horizon: H.
        terminal: A known cost of ending in each state (S,), V[H] (default 0).

    Returns:
        ``(Q, V, policy)``: Q (H, S, A), V (H + 1, S) with V[H] the terminal cost, and the
        soft-optimal policy (H, S, A), each row a distribution over actions.
    """
    from scipy.special import logsumexp  # scipy loads on first use, not with the trainers

    n_states, n_actions = cost.shape
    Q = np.empty((horizon, n_states, n_actions))
    V = np.zeros((horizon + 1, n_states))
    if terminal is not None:
        V[horizon] = terminal
    for t in range(horizon - 1, -1, -1):
        Q[t] = cost + P @ V[t + 1]
        V[t] = -logsumexp(-Q[t], axis=1)
    policy = np.exp(V[:-1, :, None] - Q)
    return Q, V, policy


def visitation(P: np.ndarray, policy: np.ndarray, start: np.ndarray) -> np.ndarray:
    """``sum_t P(s_t = s, a_t = a)`` (S, A) of a time-varying policy (H, S, A) from ``start``."""
    visits = np.asarray(start, dtype=np.float64)
    total = np.zeros(policy.shape[1:])
    for t in range(len(policy)):
        joint = visits[:, None] * policy[t]
        total += joint
        visits = np.einsum("sa,sat->t", joint, P)
    return total


def expected_counts(
    P: np.ndarray, policy: np.ndarray, features: np.ndarray, start: np.ndarray
) -> np.ndarray:
    """The feature counts ``sum_t E[f(s_t, a_t)]`` of a time-varying policy from ``start``.

    Args:
        P: Transitions (S, A, S).
        policy: (H, S, A) distributions over actions.
        features: (S, A, K).
        start: The distribution of s_0 (S,).
    """
    return np.asarray(np.einsum("sa,sak->k", visitation(P, policy, start), features))


def demonstration_counts(
    features: np.ndarray, states: np.ndarray, actions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The mean feature counts of trajectories and their start distribution.

    Args:
        features: (S, A, K).
        states: (N, H) state indices of N trajectories of H steps.
        actions: (N, H) their actions.

    Returns:
        ``(counts (K,), start (S,))``.
    """
    states = np.asarray(states, dtype=np.int64)
    actions = np.asarray(actions, dtype=np.int64)
    if states.ndim != 2 or states.shape != actions.shape or not len(states):
        raise ValueError(
            f"states and actions must be (N, H) arrays of one shape, N >= 1; got "
            f"{states.shape} and {actions.shape}."
        )
    counts = features[states, actions].sum(axis=1).mean(axis=0)
    start = np.bincount(states[:, 0], minlength=features.shape[0]) / len(states)
    return counts, start


@dataclass
class IOCResult:
    """What an IOC solver found.

    Attributes:
        weights: w (K,).
        policy: The policy the model and w give (H, S, A).
        feature_error: ``||counts(policy) - counts(demonstrations)||`` (epsilon_ioc).
        objective: The final objective (the entropy dual, or the margin objective).
        iterations: The solver's iterations.
    """

    weights: np.ndarray
    policy: np.ndarray
    feature_error: float
    objective: float
    iterations: int


@dataclass
class IOCProblem:
    """One model (a map, a site) and the demonstrations seen in it; w is shared across them.

    Attributes:
        P: The model (S, A, S).
        features: f(s, a) (S, A, K).
        states: (N, H) the demonstrations' states.
        actions: (N, H) their actions.
        terminal: A known terminal cost per state (S,), or None.
    """

    P: np.ndarray
    features: np.ndarray
    states: np.ndarray
    actions: np.ndarray
    terminal: np.ndarray | None = None

    def checked(self) -> IOCProblem:
        """The problem with float arrays, or a ValueError naming what does not fit."""
        P, features = check_features(self.P, self.features)
        states, actions = np.asarray(self.states), np.asarray(self.actions)
        demonstration_counts(features, states, actions)  # checks their shapes
        return IOCProblem(P, features, states, actions, self.terminal)


def prepare_problems(
    problems: list[IOCProblem],
) -> tuple[list[IOCProblem], np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """Checked problems, each one's share of the demonstrations, and their counts and starts.

    Raises:
        ValueError: For no problem, a problem that does not fit, or features of other K.
    """
    checked = [problem.checked() for problem in problems]
    if not checked:
        raise ValueError("give at least one IOCProblem.")
    n_features = checked[0].features.shape[2]
    if any(p.features.shape[2] != n_features for p in checked):
        raise ValueError("every problem's features must have the same K (one w is shared).")
    totals = np.array([len(p.states) for p in checked], dtype=np.float64)
    counts = [demonstration_counts(p.features, p.states, p.actions) for p in checked]
    return checked, totals / totals.sum(), counts


def maxent_ioc(
    P: np.ndarray,
    features: np.ndarray,
    states: np.ndarray,
    actions: np.ndarray,
    l2: float = 1e-6,
    max_iterations: int = 500,
    initial_weights: np.ndarray | None = None,
    terminal: np.ndarray | None = None,
) -> IOCResult:
    """Maximum (causal) entropy IOC: the w whose soft-optimal policy explains the trajectories.

    Minimises the maximum-causal-entropy dual (module docstring) plus ``l2 / 2 ||w||^2`` by
    L-BFGS, from its exact gradient ``counts(demonstrations) - counts(w) + l2 w``. One model;
    :func:`maxent_ioc_problems` shares w across several (maps).

    Args:
        P: The model (S, A, S) the IOC problem is solved in.
        features: f(s, a) (S, A, K).
        states: (N, H) the demonstrations' states (H is the horizon).
        actions: (N, H) their actions.
        l2: Ridge on w (keeps the optimum finite when the demonstrations are deterministic).
        max_iterations: L-BFGS iterations.
        initial_weights: Where to start (default 0); warm starts between rounds.
        terminal: A known terminal cost per state (S,) (e.g. not reaching a goal).

    Returns:
        The weights, the soft-optimal policy, the feature-matching error, the objective and
        the iterations.

    Raises:
        ValueError: For inconsistent shapes or a model whose rows are not distributions.
    """
    problem = IOCProblem(P, features, states, actions, terminal)
    return maxent_ioc_problems([problem], l2, max_iterations, initial_weights)[0]


def maxent_ioc_problems(
    problems: list[IOCProblem],
    l2: float = 1e-6,
    max_iterations: int = 500,
    initial_weights: np.ndarray | None = None,
) -> list[IOCResult]:
    """:func:`maxent_ioc` with one w shared by several models (maps, sites).

    The duals, each weighted by its share of the demonstrations, are summed.

    Args:
        problems: The models and their demonstrations.
        l2: Ridge on w.
        max_iterations: L-BFGS iterations.
        initial_weights: Where to start (default 0).

    Returns:
        One result per problem (the same weights; its own policy and feature error).
    """
    from scipy.optimize import minimize

    checked, shares, counts = prepare_problems(problems)
    n_features = checked[0].features.shape[2]
    w0 = np.zeros(n_features) if initial_weights is None else np.asarray(initial_weights, float)

    def objective(w: np.ndarray) -> tuple[float, np.ndarray]:
        value, gradient = 0.5 * l2 * float(w @ w), l2 * w
        for share, p, (target, start) in zip(shares, checked, counts, strict=True):
            horizon = p.states.shape[1]
            _, V, policy = soft_value_iteration(p.P, p.features @ w, horizon, p.terminal)
            value += share * float(w @ target - start @ V[0])
            gradient = gradient + share * (target - expected_counts(p.P, policy, p.features, start))
        return value, gradient

    options = {"maxiter": max_iterations, "gtol": 1e-10, "ftol": 1e-14}
    result = minimize(objective, w0, jac=True, method="L-BFGS-B", options=options)
    weights = np.asarray(result.x)
    out = []
    for p, (target, start) in zip(checked, counts, strict=True):
        horizon = p.states.shape[1]
        _, _, policy = soft_value_iteration(p.P, p.features @ weights, horizon, p.terminal)
        error = float(np.linalg.norm(expected_counts(p.P, policy, p.features, start) - target))
        out.append(IOCResult(weights, policy, error, float(result.fun), int(result.nit)))
    return out
