"""Iterative LQR (Li & Todorov 2004) for nonlinear dynamics and non-quadratic costs.

Reference §4.3 names iLQR among the optimal-control solvers that each round of DAgger for
system identification (Algorithm 4.4) may call on a learned nonlinear model, warm-started from
the previous round's solution (pass it as ``u_init``). Each iteration linearises the dynamics
and takes a second-order expansion of the cost about the current trajectory, solves the local
LQR problem backwards (the DDP recursion without the dynamics' second derivatives), and rolls
the new controls out on the true dynamics with a backtracking line search; a Levenberg-Marquardt
term ``mu I`` on ``Q_uu`` keeps each step a descent step (Tassa, Erez & Todorov 2012).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from dagger_gym.control.finite_differences import central_jacobian, gradient_hessian

__all__ = ["ilqr"]

Dynamics = Callable[[np.ndarray, np.ndarray, int], np.ndarray]
StageCost = Callable[[np.ndarray, np.ndarray, int], np.ndarray | float]
TerminalCost = Callable[[np.ndarray], np.ndarray | float]
Callback = Callable[[int, np.ndarray, np.ndarray, float], None]

_MIN_REGULARIZATION = 1e-6
_REGULARIZATION_FACTOR = 10.0
_ARMIJO = 1e-4
DEFAULT_STEPS = tuple(0.5**i for i in range(11))
"""Line-search step sizes, tried from the full step down."""


def _checked(
    values: Sequence[object], shapes: list[tuple[int, ...]], name: str
) -> list[np.ndarray]:
    """A user's derivatives as float arrays of the expected shapes, or a ``ValueError``."""
    arrays = [np.asarray(value, dtype=np.float64) for value in values]
    got = [array.shape for array in arrays]
    if got != shapes:
        raise ValueError(f"{name} returned arrays of shapes {got}; expected {shapes}.")
    return arrays


class _Problem:
    """The user's callables behind one batched interface, with their derivatives."""

    def __init__(
        self,
        dynamics: Dynamics,
        cost: StageCost,
        terminal_cost: TerminalCost | None,
        n: int,
        m: int,
        *,
        vectorized: bool,
        dynamics_jacobian: Callable[..., tuple[np.ndarray, np.ndarray]] | None,
        cost_derivatives: Callable[..., tuple[np.ndarray, ...]] | None,
        terminal_derivatives: Callable[..., tuple[np.ndarray, np.ndarray]] | None,
        fd_step: float,
        fd_step_hessian: float,
    ) -> None:
        self._dynamics, self._cost, self._terminal = dynamics, cost, terminal_cost
        self.n, self.m, self.vectorized = n, m, vectorized
        self._jacobian, self._cost_derivatives = dynamics_jacobian, cost_derivatives
        self._terminal_derivatives = terminal_derivatives
        self.fd_step, self.fd_step_hessian = fd_step, fd_step_hessian

    def _call(
        self,
        func: Callable[..., object],
        batch: int,
        shape: tuple[int, ...],
        name: str,
        *args: Any,
    ) -> np.ndarray:
        if self.vectorized:
            out = np.asarray(func(*args), dtype=np.float64)
        else:
            x, u, t = args
            points = zip(x, u, strict=True)
            out = np.array([func(x_i, u_i, t) for x_i, u_i in points], dtype=np.float64)
        if out.shape != (batch, *shape):
            raise ValueError(
                f"{name} returned shape {out.shape} for a batch of {batch}; expected "
                f"{(batch, *shape)}{' (vectorized=True)' if self.vectorized else ''}."
            )
        return out

    def step(self, x: np.ndarray, u: np.ndarray, t: int) -> np.ndarray:
        return self._call(self._dynamics, x.shape[0], (self.n,), "dynamics", x, u, t)

    def stage(self, x: np.ndarray, u: np.ndarray, t: int) -> np.ndarray:
        return self._call(self._cost, x.shape[0], (), "cost", x, u, t)

    def terminal(self, x: np.ndarray) -> np.ndarray:
        if self._terminal is None:
            return np.zeros(x.shape[0])
        if self.vectorized:
            out = np.asarray(self._terminal(x), dtype=np.float64)
        else:
            out = np.array([self._terminal(point) for point in x], dtype=np.float64)
        if out.shape != (x.shape[0],):
            raise ValueError(
                f"terminal_cost returned shape {out.shape}; expected a scalar per state."
            )
        return out

    def linearise(self, x: np.ndarray, u: np.ndarray, t: int) -> tuple[np.ndarray, ...]:
        """``(f_x, f_u, l_x, l_u, l_xx, l_uu, l_ux)`` at one point of the trajectory."""
        n = self.n
        if self._jacobian is not None:
            f_x, f_u = _checked(self._jacobian(x, u, t), [(n, n), (n, self.m)], "dynamics_jacobian")
        else:
            jac = central_jacobian(
                lambda z: self.step(z[:, :n], z[:, n:], t), np.r_[x, u], self.fd_step
            )
            f_x, f_u = jac[:, :n], jac[:, n:]
        if self._cost_derivatives is not None:
            m = self.m
            shapes = [(n,), (m,), (n, n), (m, m), (m, n)]
            derivatives = _checked(self._cost_derivatives(x, u, t), shapes, "cost_derivatives")
            return (f_x, f_u, *derivatives)
        grad, hess = gradient_hessian(
            lambda z: self.stage(z[:, :n], z[:, n:], t), np.r_[x, u], self.fd_step_hessian
        )
        return f_x, f_u, grad[:n], grad[n:], hess[:n, :n], hess[n:, n:], hess[n:, :n]

    def terminal_expansion(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._terminal is None:
            return np.zeros(self.n), np.zeros((self.n, self.n))
        if self._terminal_derivatives is not None:
            shapes = [(self.n,), (self.n, self.n)]
            l_x, l_xx = _checked(self._terminal_derivatives(x), shapes, "terminal_derivatives")
            return l_x, l_xx
        return gradient_hessian(self.terminal, x, self.fd_step_hessian)

    def nominal(self, x0: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """The open-loop rollout of ``u`` from ``x0`` and its total cost."""
        zeros = np.zeros((u.shape[0], self.m, self.n))
        x = np.zeros((u.shape[0] + 1, self.n))
        xs, us, totals = self.rollout(x0, x, u, np.zeros_like(u), zeros, np.zeros(1))
        if not np.isfinite(totals[0]):
            raise ValueError(
                "the rollout of u_init from x0 (or its cost) is not finite; start from smaller "
                "controls."
            )
        return xs[0], us[0], float(totals[0])

    def rollout(
        self,
        x0: np.ndarray,
        x: np.ndarray,
        u: np.ndarray,
        feedforward: np.ndarray,
        feedback: np.ndarray,
        alphas: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Roll ``u_t + alpha k_t + K_t (x'_t - x_t)`` out for each step size in one batch."""
        batch = alphas.shape[0]
        new_x = np.empty((batch, u.shape[0] + 1, self.n))
        new_u = np.empty((batch, *u.shape))
        total = np.zeros(batch)
        new_x[:, 0] = x0
        with np.errstate(all="ignore"):  # a diverging candidate is rejected, not reported
            for t in range(u.shape[0]):
                deviation = new_x[:, t] - x[t]
                new_u[:, t] = u[t] + alphas[:, None] * feedforward[t] + deviation @ feedback[t].T
                total += self.stage(new_x[:, t], new_u[:, t], t)
                new_x[:, t + 1] = self.step(new_x[:, t], new_u[:, t], t)
            total += self.terminal(new_x[:, -1])
        total[~np.all(np.isfinite(new_x), axis=(1, 2))] = np.inf
        return new_x, new_u, total


def _backward_pass(
    expansions: list[tuple[np.ndarray, ...]], terminal: tuple[np.ndarray, np.ndarray], mu: float
) -> tuple[np.ndarray, np.ndarray, float, float] | None:
    """The local LQR problem solved backwards; ``None`` when a ``Q_uu + mu I`` is not definite.

    Returns ``(k, K, d1, d2)``: feedforward ``(T, m)``, feedback ``(T, m, n)`` and the expected
    cost change ``alpha d1 + alpha^2 d2`` of a step of size ``alpha``.
    """
    v_x, v_xx = terminal
    horizon = len(expansions)
    n, m = expansions[0][1].shape
    feedforward, feedback = np.empty((horizon, m)), np.empty((horizon, m, n))
    d1 = d2 = 0.0
    for t in range(horizon - 1, -1, -1):
        f_x, f_u, l_x, l_u, l_xx, l_uu, l_ux = expansions[t]
        q_x, q_u = l_x + f_x.T @ v_x, l_u + f_u.T @ v_x
        q_xx = l_xx + f_x.T @ v_xx @ f_x
        q_uu = l_uu + f_u.T @ v_xx @ f_u
        q_ux = l_ux + f_u.T @ v_xx @ f_x
        try:
            factor = np.linalg.cholesky(q_uu + mu * np.eye(m))
        except np.linalg.LinAlgError:
            return None
        k_t, gain = -_cholesky_solve(factor, q_u), -_cholesky_solve(factor, q_ux)
        feedforward[t], feedback[t] = k_t, gain
        v_x = q_x + gain.T @ q_uu @ k_t + gain.T @ q_u + q_ux.T @ k_t
        v_xx = q_xx + gain.T @ q_uu @ gain + gain.T @ q_ux + q_ux.T @ gain
        v_xx = (v_xx + v_xx.T) / 2
        d1 += float(k_t @ q_u)
        d2 += 0.5 * float(k_t @ q_uu @ k_t)
    return feedforward, feedback, d1, d2


def _cholesky_solve(factor: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``A^-1 rhs`` for ``A = L L^T`` given its Cholesky factor ``L``."""
    return np.linalg.solve(factor.T, np.linalg.solve(factor, rhs))


def _regularised_backward_pass(
    expansions: list[tuple[np.ndarray, ...]],
    terminal: tuple[np.ndarray, np.ndarray],
    mu: float,
    max_regularization: float,
) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """:func:`_backward_pass` with ``mu`` raised until every ``Q_uu + mu I`` is definite."""
    solution = _backward_pass(expansions, terminal, mu)
    while solution is None and mu <= max_regularization:
        mu = max(_MIN_REGULARIZATION, mu * _REGULARIZATION_FACTOR)
        solution = _backward_pass(expansions, terminal, mu)
    if solution is None:
        raise ValueError(
            f"Q_uu stayed indefinite up to regularization {max_regularization:g}: the cost "
            "must be convex in the controls near the trajectory (check its Hessian in u)."
        )
    return (*solution, mu)


def _line_search(
    problem: _Problem,
    x0: np.ndarray,
    current: tuple[np.ndarray, np.ndarray, float],
    solution: tuple[np.ndarray, np.ndarray, float, float],
    alphas: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The largest step size whose rollout lowers the cost enough (Armijo), or ``None``.

    Vectorized problems roll every step size out in one batch; others back off one at a time.
    """
    x, u, total = current
    feedforward, feedback, d1, d2 = solution
    groups = [alphas] if problem.vectorized else [alphas[i : i + 1] for i in range(alphas.size)]
    for candidates in groups:
        xs, us, totals = problem.rollout(x0, x, u, feedforward, feedback, candidates)
        expected = -(candidates * d1 + candidates**2 * d2)
        ok = np.flatnonzero((total - totals > _ARMIJO * expected) & np.isfinite(totals))
        if ok.size:
            return xs[ok[0]], us[ok[0]], float(totals[ok[0]])
    return None


def _check_inputs(x0: object, u_init: object, max_iterations: int) -> tuple[np.ndarray, np.ndarray]:
    x0 = np.asarray(x0, dtype=np.float64)
    u = np.array(u_init, dtype=np.float64)
    if x0.ndim != 1 or x0.size == 0:
        raise ValueError(f"x0 must be a state vector of shape (n,), got shape {x0.shape}.")
    if u.ndim != 2 or u.shape[0] == 0 or u.shape[1] == 0:
        raise ValueError(
            f"u_init must have shape (T, m), one control per step, got {u.shape}; for a "
            "scalar control pass u_init[:, None]."
        )
    if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(u))):
        raise ValueError("x0 and u_init must be finite.")
    if (
        isinstance(max_iterations, bool)
        or not isinstance(max_iterations, int)
        or max_iterations < 0
    ):
        raise ValueError(f"max_iterations must be a non-negative int, got {max_iterations!r}.")
    return x0, u


def ilqr(
    dynamics: Dynamics,
    cost: StageCost,
    x0: np.ndarray,
    u_init: np.ndarray,
    *,
    terminal_cost: TerminalCost | None = None,
    dynamics_jacobian: Callable[..., tuple[np.ndarray, np.ndarray]] | None = None,
    cost_derivatives: Callable[..., tuple[np.ndarray, ...]] | None = None,
    terminal_derivatives: Callable[..., tuple[np.ndarray, np.ndarray]] | None = None,
    vectorized: bool = False,
    max_iterations: int = 100,
    tol: float = 1e-9,
    regularization: float = 0.0,
    max_regularization: float = 1e10,
    step_sizes: Sequence[float] = DEFAULT_STEPS,
    fd_step: float = 1e-6,
    fd_step_hessian: float = 1e-4,
    callback: Callback | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Iterative LQR: a locally optimal trajectory and its time-varying feedback (reference §4.3).

    Minimises ``sum_{t<T} cost(x_t, u_t, t) + terminal_cost(x_T)`` subject to
    ``x_{t+1} = dynamics(x_t, u_t, t)`` from ``x0``, starting from the controls ``u_init``.

    Args:
        dynamics: ``(x (n,), u (m,), t) -> x' (n,)``; with ``vectorized=True`` it takes and
            returns batches ``(B, n)``, ``(B, m)`` -> ``(B, n)`` (finite differences and rollouts
            then cost one call per step instead of one per point).
        cost: ``(x, u, t) -> scalar`` stage cost (``(B,)`` when vectorized).
        x0: ``(n,)`` initial state.
        u_init: ``(T, m)`` initial controls; ``T`` is the horizon.
        terminal_cost: ``x -> scalar`` (``(B,)`` when vectorized); zero if omitted.
        dynamics_jacobian: optional ``(x, u, t) -> (f_x (n, n), f_u (n, m))`` at one point;
            central finite differences otherwise.
        cost_derivatives: optional ``(x, u, t) -> (l_x, l_u, l_xx, l_uu, l_ux)`` at one point
            (e.g. :meth:`QuadraticCost.derivatives`); finite differences otherwise.
        terminal_derivatives: optional ``x -> (l_x, l_xx)``.
        vectorized: whether the callables take batches.
        max_iterations: at most this many backward/forward passes (0 returns ``u_init``'s
            trajectory with its local feedback).
        tol: stop when the expected or the achieved decrease is below ``tol * max(1, |J|)``.
        regularization: the initial ``mu`` on ``Q_uu``; it is multiplied by 10 (at least to 1e-6)
            whenever a ``Q_uu + mu I`` is indefinite or the line search fails, divided by 10
            (to 0 below 1e-6) after each accepted step, and the solver stops past
            ``max_regularization``.
        max_regularization: see ``regularization``.
        step_sizes: line-search step sizes, tried in order; a step is taken if it lowers the cost
            by at least 1e-4 of the decrease the local model predicts.
        fd_step: relative step of the dynamics' finite differences.
        fd_step_hessian: relative step of the cost's second differences.
        callback: ``(iteration, x, u, cost)``, called with the initial trajectory (iteration 0)
            and after each iteration; the costs it sees never increase.

    Returns:
        ``(x, u, K, k)``: states ``(T + 1, n)``, controls ``(T, m)``, and the local feedback in
        :func:`~dagger_gym.control.tvlqr`'s form, ``u_t = -K_t x_t + k_t`` (``K`` ``(T, m, n)``,
        ``k`` ``(T, m)``), which reproduces ``u`` on ``x`` and corrects deviations from it.

    Raises:
        ValueError: for bad shapes, a callable returning the wrong shape, a non-finite initial
            rollout, or a cost whose ``Q_uu`` stays indefinite at ``max_regularization``.
    """
    x0, u = _check_inputs(x0, u_init, max_iterations)
    problem = _Problem(
        dynamics,
        cost,
        terminal_cost,
        x0.shape[0],
        u.shape[1],
        vectorized=vectorized,
        dynamics_jacobian=dynamics_jacobian,
        cost_derivatives=cost_derivatives,
        terminal_derivatives=terminal_derivatives,
        fd_step=fd_step,
        fd_step_hessian=fd_step_hessian,
    )
    x, u, total = problem.nominal(x0, u)
    if callback is not None:
        callback(0, x, u, total)
    alphas = np.asarray(step_sizes, dtype=np.float64)
    mu, iteration, expansions = float(regularization), 0, None
    while True:
        if expansions is None:
            expansions = [problem.linearise(x[t], u[t], t) for t in range(u.shape[0])]
            terminal = problem.terminal_expansion(x[-1])
        feedforward, feedback, d1, d2, mu = _regularised_backward_pass(
            expansions, terminal, mu, max_regularization
        )
        threshold = tol * max(1.0, abs(total))
        if iteration >= max_iterations or -(d1 + d2) <= threshold:
            break
        iteration += 1
        step = _line_search(problem, x0, (x, u, total), (feedforward, feedback, d1, d2), alphas)
        if step is None:
            mu = max(_MIN_REGULARIZATION, mu * _REGULARIZATION_FACTOR)
        else:
            improvement = total - step[2]
            (x, u, total), expansions = step, None
            mu = mu / _REGULARIZATION_FACTOR
            mu = mu if mu >= _MIN_REGULARIZATION else 0.0
        if callback is not None:
            callback(iteration, x, u, total)
        if step is None and mu > max_regularization:
            break  # the last gains still belong to x: no step was taken since
        if step is not None and improvement <= threshold:
            max_iterations = iteration  # one more backward pass, for the gains of the new x
    gains = -feedback
    return x, u, gains, u + np.einsum("tmn,tn->tm", gains, x[:-1])
