"""Linear-quadratic regulators: the "expert" L of the reference's helicopter experiments.

Reference §4.3 (Figure 19) compares the system-identification methods with "L", the optimal
controller of the true model linearised about the target: the infinite-horizon LQR for hover
(:func:`dlqr`) and the finite-horizon, time-varying LQR along the funnel's trajectory
(:func:`tvlqr`). The same solvers compute each round's policy in a learned linear model
(Algorithms 4.3 and 4.4, "solve the optimal control problem in the model").

Both use the cost ``x'Qx + u'Ru`` without a factor 1/2, as :func:`scipy.linalg.solve_discrete_are`
does, and the control ``u = -K x`` (plus ``k`` for :func:`tvlqr`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["dlqr", "tvlqr"]

_SYMMETRY_TOL = 1e-8
_PSD_TOL = 1e-10


def _as_float_array(value: object, name: str) -> np.ndarray:
    """``value`` as a finite float64 array; raises a ``TypeError``/``ValueError`` naming it."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise TypeError(
            f"{name} must be an array of numbers, got {type(value).__name__}."
        ) from error
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} holds NaN or infinite entries; every entry must be finite.")
    return array


def _check_shape(array: np.ndarray, shape: tuple[int, ...], name: str, hint: str = "") -> None:
    if array.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {array.shape}.{hint}")


def check_symmetric(matrix: np.ndarray, name: str) -> None:
    """Raises a ``ValueError`` unless each square matrix in ``matrix`` (..., d, d) is symmetric."""
    scale = max(1.0, float(np.max(np.abs(matrix), initial=0.0)))
    asymmetry = float(np.max(np.abs(matrix - np.swapaxes(matrix, -1, -2)), initial=0.0))
    if asymmetry > _SYMMETRY_TOL * scale:
        raise ValueError(
            f"{name} must be symmetric (largest |M - M'| entry is {asymmetry:.3g}); "
            "pass (M + M.T) / 2, which defines the same quadratic cost."
        )


def check_psd(matrix: np.ndarray, name: str, *, strict: bool = False) -> None:
    """Raises unless each symmetric matrix in ``matrix`` is positive semidefinite (or definite).

    Args:
        matrix: ``(..., d, d)`` matrices, already checked symmetric.
        name: the argument's name, for the message.
        strict: require positive definiteness (the control cost ``R``: without it the minimising
            control is not unique).
    """
    check_symmetric(matrix, name)
    eigenvalues = np.linalg.eigvalsh(matrix)
    smallest = float(eigenvalues.min(initial=np.inf))
    scale = max(1.0, float(np.abs(eigenvalues).max(initial=0.0)))
    if strict and smallest <= _PSD_TOL * scale:
        raise ValueError(
            f"{name} must be positive definite (smallest eigenvalue {smallest:.3g}); a control "
            "cost that is flat in some direction has no unique minimiser: add a small multiple "
            "of the identity."
        )
    if not strict and smallest < -_PSD_TOL * scale:
        raise ValueError(
            f"{name} must be positive semidefinite (smallest eigenvalue {smallest:.3g}); "
            "a negative state cost makes the minimum unbounded."
        )


def dlqr(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, N: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Infinite-horizon discrete-time LQR: the hover expert of reference §4.3.

    Minimises ``sum_t x_t'Q x_t + u_t'R u_t + 2 x_t'N u_t`` subject to ``x_{t+1} = A x_t + B u_t``
    with scipy's Riccati solver (:func:`scipy.linalg.solve_discrete_are`), whose stabilising
    solution ``P`` gives ``K = (R + B'PB)^{-1} (B'PA + N')``.

    Args:
        A: ``(n, n)`` state matrix.
        B: ``(n, m)`` control matrix.
        Q: ``(n, n)`` symmetric positive semidefinite state cost.
        R: ``(m, m)`` symmetric positive definite control cost.
        N: optional ``(n, m)`` cross cost; then ``[[Q, N], [N', R]]`` must be semidefinite.

    Returns:
        ``(K, P)``: the gain ``(m, n)`` of the control ``u = -K x`` and the cost-to-go matrix
        ``(n, n)``, ``V(x) = x'Px``.

    Raises:
        ValueError: for bad shapes, an asymmetric or indefinite cost, or a system that no
            control stabilises (an unstable or marginal mode that ``B`` cannot reach).
    """
    A = _as_float_array(A, "A")
    B = _as_float_array(B, "B")
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"A must be a square (n, n) matrix, got shape {A.shape}.")
    n = A.shape[0]
    if B.ndim == 1:
        B = B[:, None]
    if B.ndim != 2 or B.shape[0] != n:
        raise ValueError(f"B must have shape ({n}, m) to match A {A.shape}, got {B.shape}.")
    m = B.shape[1]
    Q = _as_float_array(Q, "Q")
    R = _as_float_array(R, "R")
    _check_shape(Q, (n, n), "Q")
    _check_shape(R, (m, m), "R")
    check_psd(R, "R", strict=True)
    if N is None:
        check_psd(Q, "Q")
    else:
        N = _as_float_array(N, "N")
        _check_shape(N, (n, m), "N")
        check_symmetric(Q, "Q")
        check_psd(np.block([[Q, N], [N.T, R]]), "the joint cost [[Q, N], [N', R]]")
    import scipy.linalg  # here, not at import: 14 MiB and 0.2 s that most runs never use

    try:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R, s=N)
    except (np.linalg.LinAlgError, ValueError) as error:
        raise ValueError(
            f"no stabilising LQR solution for this (A, B, Q, R): {error} The pair (A, B) must be "
            "stabilisable (every mode of A with |eigenvalue| >= 1 reachable through B)."
        ) from error
    P = (P + P.T) / 2
    cross = B.T @ P @ A if N is None else B.T @ P @ A + N.T
    K = np.linalg.solve(R + B.T @ P @ B, cross)
    radius = float(np.max(np.abs(np.linalg.eigvals(A - B @ K))))
    if radius >= 1.0 - 1e-9:
        raise ValueError(
            f"the LQR closed loop A - BK is not stable (spectral radius {radius:.6g}): a mode of A "
            "on or outside the unit circle is not stabilisable through B, or is neither reached "
            "by B nor penalised by Q. Check that (A, B) is stabilisable."
        )
    return K, P


def _per_step(value: object, name: str, horizon: int, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as ``(horizon, *shape)``, broadcasting one ``shape`` array over every step."""
    array = _as_float_array(value, name)
    if array.shape == shape:
        return np.broadcast_to(array, (horizon, *shape))
    _check_shape(array, (horizon, *shape), name, f" (or {shape} for the same value at every step)")
    return array


def _check_tvlqr_dynamics(A: object, B: object) -> tuple[np.ndarray, np.ndarray]:
    A = _as_float_array(A, "A")
    B = _as_float_array(B, "B")
    if A.ndim != 3 or A.shape[1] != A.shape[2] or A.shape[0] == 0:
        raise ValueError(
            f"A must have shape (T, n, n), one state matrix per step, got {A.shape}; for a "
            "time-invariant model pass np.repeat(A[None], T, axis=0)."
        )
    horizon, n = A.shape[0], A.shape[1]
    if B.ndim != 3 or B.shape[:2] != (horizon, n):
        raise ValueError(
            f"B must have shape ({horizon}, {n}, m) to match A {A.shape}, got {B.shape}."
        )
    return A, B


def tvlqr(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    Qf: np.ndarray | None = None,
    c: np.ndarray | None = None,
    x_ref: np.ndarray | None = None,
    u_ref: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Finite-horizon time-varying affine LQR with tracking: the funnel expert of reference §4.3.

    Minimises, over ``u_0..u_{T-1}`` with ``x_{t+1} = A_t x_t + B_t u_t + c_t``,

        ``sum_{t<T} (x_t - r_t)'Q_t(x_t - r_t) + (u_t - v_t)'R_t(u_t - v_t)
        + (x_T - r_T)'Qf(x_T - r_T)``,   ``r = x_ref``, ``v = u_ref``.

    Derivation (backward Riccati recursion). Write ``V_{t+1}(y) = y'P y - 2 p'y + const`` with
    ``P_T = Qf``, ``p_T = Qf r_T``. Substituting ``y = A x + B u + c`` (dropping the index t),
    the stage's cost-to-go is the quadratic ``[x; u]'H[x; u] - 2 g'[x; u] + const`` with
    ``H_uu = R + B'PB``, ``H_ux = B'PA``, ``H_xx = Q + A'PA``, and, with ``s = p - Pc``,
    ``g_x = Q r + A's``, ``g_u = R v + B's``. Setting its gradient in ``u`` to zero gives
    ``u = -K x + k`` with ``K = H_uu^{-1} H_ux`` and ``k = H_uu^{-1} g_u``; putting it back
    (the Schur complement) gives ``P_t = Q + A'P(A - BK)`` and
    ``p_t = g_x - K'g_u = Q r - K'R v + (A - BK)'s``.

    Args:
        A: ``(T, n, n)`` state matrices; the horizon ``T`` is ``len(A)``.
        B: ``(T, n, m)`` control matrices.
        Q: ``(T, n, n)`` or ``(n, n)`` symmetric positive semidefinite state costs.
        R: ``(T, m, m)`` or ``(m, m)`` symmetric positive definite control costs.
        Qf: ``(n, n)`` terminal state cost; defaults to the last step's ``Q``.
        c: ``(T, n)`` (or ``(n,)``) affine terms of the dynamics; defaults to zero.
        x_ref: ``(T + 1, n)`` (or ``(n,)``) target states; defaults to zero.
        u_ref: ``(T, m)`` (or ``(m,)``) target controls; defaults to zero.

    Returns:
        ``(K, k, P, p)``: the policy ``u_t = -K_t x_t + k_t`` (``K`` ``(T, m, n)``, ``k``
        ``(T, m)``) and the cost-to-go ``V_t(x) = x'P_t x - 2 p_t'x + const`` (``P``
        ``(T + 1, n, n)``, ``p`` ``(T + 1, n)``).

    Raises:
        ValueError: for bad shapes or an asymmetric or indefinite cost.
    """
    A, B = _check_tvlqr_dynamics(A, B)
    horizon, n, m = B.shape
    Q = _per_step(Q, "Q", horizon, (n, n))
    R = _per_step(R, "R", horizon, (m, m))
    check_psd(Q, "Q")
    check_psd(R, "R", strict=True)
    Qf = Q[-1] if Qf is None else _as_float_array(Qf, "Qf")
    _check_shape(Qf, (n, n), "Qf")
    check_psd(Qf, "Qf")
    c = np.zeros((horizon, n)) if c is None else _per_step(c, "c", horizon, (n,))
    x_ref = (
        np.zeros((horizon + 1, n))
        if x_ref is None
        else _per_step(x_ref, "x_ref", horizon + 1, (n,))
    )
    u_ref = np.zeros((horizon, m)) if u_ref is None else _per_step(u_ref, "u_ref", horizon, (m,))

    K = np.empty((horizon, m, n))
    k = np.empty((horizon, m))
    P = np.empty((horizon + 1, n, n))
    p = np.empty((horizon + 1, n))
    P[horizon] = Qf
    import scipy.linalg  # here, not at import (see dlqr)

    p[horizon] = Qf @ x_ref[horizon]
    for t in range(horizon - 1, -1, -1):
        A_t, B_t, P_next = A[t], B[t], P[t + 1]
        s = p[t + 1] - P_next @ c[t]
        PA = P_next @ A_t
        H_uu = R[t] + B_t.T @ P_next @ B_t
        g_u = R[t] @ u_ref[t] + B_t.T @ s
        # One factorisation for both solves; H_uu is PD because R_t is and P_{t+1} is PSD.
        factor = scipy.linalg.cho_factor(H_uu)
        K[t] = scipy.linalg.cho_solve(factor, B_t.T @ PA)
        k[t] = scipy.linalg.cho_solve(factor, g_u)
        closed = A_t - B_t @ K[t]
        P_t = Q[t] + A_t.T @ P_next @ closed
        # Symmetrise so that rounding does not accumulate over long horizons.
        P[t] = (P_t + P_t.T) / 2
        p[t] = Q[t] @ x_ref[t] - K[t].T @ R[t] @ u_ref[t] + closed.T @ s
    return K, k, P, p
