"""Dynamic programming for finite MDPs, plain and optimistic (reference §5.1, Algorithm 5.2).

Costs are minimised throughout: ``C[s, a]`` is the expected cost of action ``a`` in state ``s``
and ``P[s, a, s']`` the probability of moving to ``s'``. Three criteria share one backup:

- discounted (``gamma`` given): ``V(s) = min_a C(s, a) + gamma sum_s' P(s, a, s') V(s')``;
- finite horizon (``horizon`` given, ``gamma`` optional, default 1): ``V`` has ``horizon + 1``
  rows, the last zero, and the policy is time-varying;
- average cost (neither): relative value iteration for ``g + h(s) = min_a C(s, a) + P h``,
  run on the aperiodic transform ``tau P + (1 - tau) I`` (Puterman 1994, §8.5.4), which has the
  same gain and optimal policies and makes the iteration converge on periodic chains too.

The optimistic versions let the model range over the L1 confidence set
``{P' : ||P'(s, a) - P_hat(s, a)||_1 <= radius[s, a]}`` and pick, jointly with the policy, the
model of lowest cost-to-go (the lower bound of §5.1). The inner minimisation over the set is
solved exactly by :func:`optimistic_transitions`, Algorithm 5.2's sort-and-move-mass rule.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = [
    "l1_confidence_radius",
    "optimistic_relative_value_iteration",
    "optimistic_transitions",
    "optimistic_value_iteration",
    "policy_average_cost",
    "policy_values",
    "relative_value_iteration",
    "value_iteration",
]

APERIODICITY = 0.5
"""tau of the aperiodic transform used by the average-cost iterations."""

_ROW_TOLERANCE = 1e-8

Backup = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""V (S,) -> (expected next cost-to-go (S, A), the transition model used (S, A, S))."""


def _check_model(P: np.ndarray, C: np.ndarray, name: str = "P") -> tuple[np.ndarray, np.ndarray]:
    P = np.asarray(P, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    if P.ndim != 3 or P.shape[0] != P.shape[2] or P.shape[0] == 0 or P.shape[1] == 0:
        raise ValueError(
            f"{name} must have shape (S, A, S) (from state, action, to state); got {P.shape}."
        )
    if C.shape != P.shape[:2]:
        raise ValueError(
            f"C must have shape (S, A) = {P.shape[:2]} to match {name}; got {C.shape}."
        )
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(C))):
        raise ValueError(f"{name} and C must be finite (no NaN or inf).")
    if np.any(P < 0):
        raise ValueError(f"{name} has negative probabilities; every entry must be in [0, 1].")
    sums = P.sum(axis=2)
    bad = np.argwhere(np.abs(sums - 1.0) > _ROW_TOLERANCE)
    if len(bad):
        s, a = bad[0]
        raise ValueError(
            f"{name}[{s}, {a}, :] sums to {sums[s, a]:.6g}, not 1: every row {name}[s, a, :] must "
            f"be a probability distribution (normalise: {name} / {name}.sum(-1, keepdims=True))."
        )
    return P, C


def _check_criterion(gamma: float | None, horizon: int | None) -> None:
    if horizon is not None:
        if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
            raise ValueError(f"horizon must be a positive int (or None); got {horizon!r}.")
        if gamma is not None and not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1] with a horizon; got {gamma!r}.")
    elif gamma is not None and not 0.0 <= gamma < 1.0:
        raise ValueError(
            f"gamma must be in [0, 1) for the infinite-horizon discounted criterion; got "
            f"{gamma!r} (pass horizon= for a finite horizon, or gamma=None for average cost)."
        )


def _check_iterations(tol: float, max_iterations: int) -> None:
    if not tol > 0:
        raise ValueError(f"tol must be positive; got {tol!r}.")
    if max_iterations < 1:
        raise ValueError(f"max_iterations must be at least 1; got {max_iterations!r}.")


def _check_radius(radius: float | np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    radius = np.asarray(radius, dtype=np.float64)
    if radius.ndim != 0 and radius.shape != shape:
        raise ValueError(
            f"radius must be a number or have shape (S, A) = {shape}; got {radius.shape}."
        )
    if np.any(np.isnan(radius)) or np.any(radius < 0):
        raise ValueError("radius must be >= 0 everywhere (inf allowed: an unconstrained row).")
    return np.broadcast_to(radius, shape)


def optimistic_transitions(
    P_hat: np.ndarray, radius: float | np.ndarray, V: np.ndarray
) -> np.ndarray:
    """The model of the L1 confidence set with the lowest expected cost-to-go (Algorithm 5.2).

    For each ``(s, a)`` this solves ``min_q q . V`` over distributions ``q`` with
    ``||q - P_hat(s, a)||_1 <= radius[s, a]`` exactly: sort the next states by ``V``; add
    ``min(radius / 2, 1 - q(s_low))`` to the state of *lowest* cost-to-go ``s_low`` and take the
    same mass away from the states of *highest* cost-to-go first, emptying each before the
    next. Moving mass ``delta`` costs ``2 delta`` of L1 budget, hence ``radius / 2``.
    (Costs: low ``V`` is good, so optimism moves mass down the value order.)

    Args:
        P_hat: Nominal model, (S, A, S).
        radius: L1 radii, a number or (S, A); ``inf`` leaves a row unconstrained.
        V: Cost-to-go of the next states, (S,).

    Returns:
        The optimistic model, (S, A, S); ties in ``V`` are broken by state index.
    """
    P_hat = np.asarray(P_hat, dtype=np.float64)
    radius = np.asarray(radius, dtype=np.float64)
    order = np.argsort(V, kind="stable")
    q = P_hat[:, :, order]  # columns from the lowest to the highest cost-to-go
    moved = np.minimum(radius / 2.0, 1.0 - q[:, :, 0])
    donors = q[:, :, :0:-1]  # highest cost-to-go first, the lowest state excluded
    before = np.cumsum(donors, axis=2) - donors
    taken = np.clip(moved[..., None] - before, 0.0, donors)
    q = q.copy()
    q[:, :, 0] += moved
    q[:, :, :0:-1] -= taken
    result = np.empty_like(q)
    result[:, :, order] = q
    return result


def _discounted(
    backup: Backup, C: np.ndarray, gamma: float, tol: float, max_iterations: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    V = np.zeros(C.shape[0])
    # ||V_(n+1) - V*|| <= gamma / (1 - gamma) ||V_(n+1) - V_n||, so this stop is tol-accurate.
    threshold = tol * (1.0 - gamma) / gamma if gamma > 0 else np.inf
    for _ in range(max_iterations):
        expected, model = backup(V)
        Q = C + gamma * expected
        V_new = Q.min(axis=1)
        change = np.max(np.abs(V_new - V))
        V = V_new
        if change <= threshold:
            return V, Q.argmin(axis=1), model
    raise RuntimeError(
        f"Discounted value iteration did not reach tol={tol} in {max_iterations} iterations; "
        "raise max_iterations or tol."
    )


def _finite_horizon(
    backup: Backup, C: np.ndarray, gamma: float, horizon: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n_states, n_actions = C.shape
    V = np.zeros((horizon + 1, n_states))
    policy = np.zeros((horizon, n_states), dtype=np.int64)
    models = np.empty((horizon, n_states, n_actions, n_states))
    for t in range(horizon - 1, -1, -1):
        expected, models[t] = backup(V[t + 1])
        Q = C + gamma * expected
        V[t], policy[t] = Q.min(axis=1), Q.argmin(axis=1)
    return V, policy, models


def _average(
    backup: Backup, C: np.ndarray, tol: float, max_iterations: int
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    tau = APERIODICITY
    W = np.zeros(C.shape[0])
    for _ in range(max_iterations):
        expected, model = backup(W)
        Q = C + tau * expected
        W_new = Q.min(axis=1) + (1.0 - tau) * W
        increment = W_new - W
        W = W_new - W_new.min()  # relative VI: only differences of W matter
        if increment.max() - increment.min() <= tol:
            gain = 0.5 * float(increment.max() + increment.min())
            # W is the transformed chain's bias; the original chain's is tau * W.
            return gain, tau * W, Q.argmin(axis=1), model
    raise RuntimeError(
        f"Relative value iteration did not reach tol={tol} in {max_iterations} iterations: the "
        "MDP may be multichain (its optimal average cost differs between states), where the "
        "average-cost criterion has no single gain. Use gamma= or horizon=, or raise tol."
    )


def _plain_backup(P: np.ndarray) -> Backup:
    return lambda V: (P @ V, P)


def _optimistic_backup(P_hat: np.ndarray, radius: np.ndarray) -> Backup:
    def backup(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        model = optimistic_transitions(P_hat, radius, V)
        return model @ V, model

    return backup


def value_iteration(
    P: np.ndarray,
    C: np.ndarray,
    gamma: float | None = None,
    horizon: int | None = None,
    tol: float = 1e-10,
    max_iterations: int = 100_000,
) -> tuple[np.ndarray, np.ndarray]:
    """Optimal cost-to-go and policy of a finite MDP (costs minimised).

    Args:
        P: Transition probabilities, (S, A, S).
        C: Expected costs, (S, A).
        gamma: Discount; with ``horizon=None`` the infinite-horizon discounted criterion.
        horizon: Finite horizon H (``gamma`` then defaults to 1).
        tol: Accuracy: sup-norm error of V (discounted), span of the last increment (average).
        max_iterations: Iterations before giving up (RuntimeError).

    Returns:
        ``(V, policy)``: discounted, V (S,) and policy (S,); finite horizon, V (H + 1, S) with
        V[H] = 0 and policy (H, S); average cost, V is the bias h (S,) with min(h) = 0 (see
        :func:`relative_value_iteration` for the gain) and policy (S,).
    """
    if gamma is None and horizon is None:
        _, V, policy = relative_value_iteration(P, C, tol, max_iterations)
        return V, policy
    P, C = _check_model(P, C)
    _check_criterion(gamma, horizon)
    _check_iterations(tol, max_iterations)
    if horizon is not None:
        V, policy, _ = _finite_horizon(
            _plain_backup(P), C, 1.0 if gamma is None else gamma, horizon
        )
        return V, policy
    assert gamma is not None  # the average-cost criterion (neither given) returned above
    V, policy, _ = _discounted(_plain_backup(P), C, float(gamma), tol, max_iterations)
    return V, policy


def relative_value_iteration(
    P: np.ndarray, C: np.ndarray, tol: float = 1e-10, max_iterations: int = 100_000
) -> tuple[float, np.ndarray, np.ndarray]:
    """Average-cost optimal gain, bias and policy of a unichain or communicating MDP.

    Returns:
        ``(gain, h, policy)`` with ``gain + h(s) = min_a C(s, a) + sum_s' P(s, a, s') h(s')``
        to within ``tol``, ``min(h) = 0``.
    """
    P, C = _check_model(P, C)
    _check_iterations(tol, max_iterations)
    gain, V, policy, _ = _average(_plain_backup(P), C, tol, max_iterations)
    return gain, V, policy


def optimistic_value_iteration(
    P_hat: np.ndarray,
    C: np.ndarray,
    radius: float | np.ndarray,
    gamma: float | None = None,
    horizon: int | None = None,
    tol: float = 1e-10,
    max_iterations: int = 100_000,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Jointly optimal policy and model over an L1 confidence set (Algorithm 5.2).

    Value iteration in which every backup uses :func:`optimistic_transitions` of the current
    cost-to-go, so V is the lowest cost-to-go of any model in the set.

    Args:
        P_hat: Nominal (e.g. empirical) model, (S, A, S).
        C: Expected costs, (S, A).
        radius: L1 radius of each row's confidence set, a number or (S, A); ``inf`` allowed.
        gamma: Discount (as in :func:`value_iteration`).
        horizon: Finite horizon (as in :func:`value_iteration`).
        tol: As in :func:`value_iteration`.
        max_iterations: As in :func:`value_iteration`.

    Returns:
        ``(V, policy, P_opt)`` shaped as :func:`value_iteration`'s, plus the optimistic model:
        (S, A, S), or (H, S, A, S) for a finite horizon (row t is the model of step t).
    """
    if gamma is None and horizon is None:
        _, V, policy, P_opt = optimistic_relative_value_iteration(
            P_hat, C, radius, tol, max_iterations
        )
        return V, policy, P_opt
    P_hat, C = _check_model(P_hat, C, "P_hat")
    radius = _check_radius(radius, C.shape)
    _check_criterion(gamma, horizon)
    _check_iterations(tol, max_iterations)
    backup = _optimistic_backup(P_hat, radius)
    if horizon is not None:
        return _finite_horizon(backup, C, 1.0 if gamma is None else gamma, horizon)
    assert gamma is not None  # the average-cost criterion (neither given) returned above
    return _discounted(backup, C, float(gamma), tol, max_iterations)


def optimistic_relative_value_iteration(
    P_hat: np.ndarray,
    C: np.ndarray,
    radius: float | np.ndarray,
    tol: float = 1e-10,
    max_iterations: int = 100_000,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Average-cost optimistic planning: UCRL2's extended value iteration (Jaksch et al. 2010).

    Returns:
        ``(gain, h, policy, P_opt)``: the optimistic (lowest) average cost, its bias, the
        policy and the model of the confidence set that achieves it.
    """
    P_hat, C = _check_model(P_hat, C, "P_hat")
    radius = _check_radius(radius, C.shape)
    _check_iterations(tol, max_iterations)
    return _average(_optimistic_backup(P_hat, radius), C, tol, max_iterations)


def _policy_chain(
    P: np.ndarray, C: np.ndarray, policy: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    P, C = _check_model(P, C)
    policy = np.asarray(policy)
    n_states, n_actions = C.shape
    if policy.shape != (n_states,) or not np.issubdtype(policy.dtype, np.integer):
        raise ValueError(f"policy must be an int array of shape ({n_states},); got {policy.shape}.")
    if np.any(policy < 0) or np.any(policy >= n_actions):
        raise ValueError(f"policy's actions must be in [0, {n_actions}).")
    states = np.arange(n_states)
    return P[states, policy], C[states, policy]


def policy_values(P: np.ndarray, C: np.ndarray, policy: np.ndarray, gamma: float) -> np.ndarray:
    """Discounted cost-to-go of a stationary deterministic policy: ``(I - gamma P_pi)^-1 C_pi``."""
    _check_criterion(gamma, None)
    if gamma is None:
        raise ValueError("policy_values needs a discount gamma in [0, 1).")
    chain, cost = _policy_chain(P, C, policy)
    return np.linalg.solve(np.eye(len(cost)) - gamma * chain, cost)


def policy_average_cost(P: np.ndarray, C: np.ndarray, policy: np.ndarray) -> float:
    """Long-run average cost of a stationary deterministic policy whose chain is unichain.

    The stationary distribution d solves ``d P_pi = d``, ``sum d = 1`` (least squares, so a
    chain with transient states is fine); the average cost is ``d . C_pi``.
    """
    chain, cost = _policy_chain(P, C, policy)
    n_states = len(cost)
    system = np.vstack([chain.T - np.eye(n_states), np.ones((1, n_states))])
    target = np.zeros(n_states + 1)
    target[-1] = 1.0
    stationary = np.linalg.lstsq(system, target, rcond=None)[0]
    return float(stationary @ cost)


def l1_confidence_radius(
    visits: np.ndarray, n_states: int, n_actions: int, timesteps: int, delta: float
) -> np.ndarray:
    """The reference's L1 confidence radius of each empirical row (§5.1, after Weissman et al.).

    ``radius = sqrt((2 S ln 2 + 2 ln(S A t / delta)) / n(s, a))``: by Weissman et al.'s (2003)
    inequality ``P(||P_hat - P||_1 >= eps) <= 2^S exp(-n eps^2 / 2)``, with a union bound over
    the S A rows and the t steps so far, every row's set holds the true one with probability at
    least ``1 - delta``. The reference writes N (iterations) for t; t makes it anytime.

    Args:
        visits: Visits n(s, a), (S, A); an unvisited row has radius inf.
        n_states: S.
        n_actions: A.
        timesteps: Steps t so far (at least 1 is used).
        delta: Failure probability in (0, 1).
    """
    numerator = 2.0 * n_states * math.log(2.0) + 2.0 * math.log(
        n_states * n_actions * max(timesteps, 1) / delta
    )
    with np.errstate(divide="ignore"):
        return np.where(visits > 0, np.sqrt(numerator / np.maximum(visits, 1)), np.inf)
