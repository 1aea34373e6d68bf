"""Subspace identification: a linear information state learned from histories (reference §5.2).

When the observation z is not the state (a control applied one step late and not observed;
sensors that see position and attitude but no velocities), no model of z alone predicts the
next z. Reference §5.2 learns instead an information state phi = I(h) of the history h, its
update phi' = tau(phi, a, z) and a predictor of the next observation from (phi, a); a
controller is then solved in that model. Subspace methods (Van Overschee & De Moor 1996; Boots
& Gordon 2011) learn I linearly:

1. The past of step t is the window ``h_t = [z_t, ..., z_{t-p+1}, a_{t-1}, ..., a_{t-p}]``
   (``past=p`` steps; before an episode's first step the window holds the first observation
   and the target action, as the controller's does), the future ``F_t = [z_{t+1}, ...,
   z_{t+f}]`` under the future actions ``U_t = [a_t, ..., a_{t+f-1}]`` (``future=f``).
2. Ridge regression of F on (h, U, 1) gives the part of the future the past predicts,
   ``L_h h``; the SVD of ``L_h Sigma_h^{1/2}`` (the cross-covariance of the past and the
   future, whitened in the past) orders its directions, and the information state is the first
   ``n`` of them, ``phi = U_n' L_h (h - mean h)``. ``n`` is chosen from the singular values:
   those above ``rank_tol`` times the largest (reported as ``latent_dim`` and
   ``singular_values``).
3. A linear model of phi, ``phi' = A phi + B a + c``, and of the observation, ``z = C phi +
   d``, by ridge regression on the same windows (``h_{t+1}`` is a shift of ``(h_t, a_t,
   z_{t+1})``, so every regression is a linear map of one window vector).
4. LQR in that model with the observation cost ``(C phi + d - z_ref)' Q (...) + (a - a_ref)' R
   (...)`` about the model's steady state nearest the target. As ``phi`` is linear in the
   window, the controller is affine in the window: :class:`HistoryController`, SB3-style
   recurrent (``predict(obs, state, episode_start)``, the window carried in ``state``).

Everything is computed from the second moments of the window vectors ``w_t = [h_t, U_t, F_t,
1]``, summed once per round (:meth:`SubspaceModel.update`), so a round costs the same however
much data there is. Whether the joint update (the subspace and the regression on it, refitted
each round) is no-regret the reference leaves open: the features phi change with the data, so
the regression's Follow-the-Leader guarantee does not carry over as such. The trainers log its
online loss (the one-step error of z on each round's new data before the update) so it can be
measured.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.control import dlqr
from dagger_gym.sysid.controllers import AffineController, ControlTask, steady_state
from dagger_gym.sysid.history import HistoryController

__all__ = ["HistoryController", "SubspaceModel", "segments"]


def segments(states: np.ndarray, next_states: np.ndarray, steps: np.ndarray) -> list[slice]:
    """The runs of consecutive transitions of one episode in collection order.

    Row i continues row i - 1 when its step follows and its observation is the previous row's
    next observation (the collectors append an episode's transitions in order).
    """
    if len(steps) == 0:
        return []
    follows = (np.diff(steps) == 1) & np.all(states[1:] == next_states[:-1], axis=1)
    starts = np.flatnonzero(np.concatenate([[True], ~follows]))
    ends = np.append(starts[1:], len(steps))
    return [slice(int(a), int(b)) for a, b in zip(starts, ends, strict=True)]


class _Layout:
    """Where each part of a window vector lies: ``[h (z part, a part), U, F, 1]``."""

    def __init__(self, obs_dim: int, control_dim: int, past: int, future: int) -> None:
        self.nz, self.na, self.p, self.f = obs_dim, control_dim, past, future
        self.hz = past * obs_dim  # z_t, ..., z_{t-p+1}
        self.h = self.hz + past * control_dim  # then a_{t-1}, ..., a_{t-p}
        self.u = slice(self.h, self.h + future * control_dim)
        self.F = slice(self.u.stop, self.u.stop + future * obs_dim)
        self.size = self.F.stop + 1

    def windows(
        self, z: np.ndarray, a: np.ndarray, a_pad: np.ndarray, need_future: bool = True
    ) -> np.ndarray:
        """Window vectors of one episode's observations z_0..z_L and actions a_0..a_{L-1}."""
        L = len(a)
        p, f = self.p, self.f
        last = L - f if need_future else L - 1
        if last < 0:
            return np.zeros((0, self.size))
        Z = np.concatenate([np.repeat(z[:1], p - 1, axis=0), z])  # Z[t + p - 1] = z_t
        A = np.concatenate([np.repeat(a_pad[None], p, axis=0), a])  # A[t + p] = a_t
        t = np.arange(last + 1)
        parts = [Z[t + p - 1 - j] for j in range(p)]
        parts += [A[t + p - 1 - j] for j in range(p)]
        parts += [A[np.minimum(t + p + j, len(A) - 1)] for j in range(f)]
        parts += [Z[np.minimum(t + p + j, len(Z) - 1)] for j in range(f)]
        parts.append(np.ones((len(t), 1)))
        return np.hstack(parts)

    def shift(self) -> np.ndarray:
        """S with ``h_{t+1} = S w_t``: z_{t+1} first, the older z's, a_t, the older a's."""
        S = np.zeros((self.h, self.size))
        nz, na, p = self.nz, self.na, self.p
        S[:nz, self.F.start : self.F.start + nz] = np.eye(nz)
        for j in range(1, p):
            S[j * nz : (j + 1) * nz, (j - 1) * nz : j * nz] = np.eye(nz)
        S[self.hz : self.hz + na, self.u.start : self.u.start + na] = np.eye(na)
        for j in range(1, p):
            rows = slice(self.hz + j * na, self.hz + (j + 1) * na)
            S[rows, self.hz + (j - 1) * na : self.hz + j * na] = np.eye(na)
        return S


def _ridge(M: np.ndarray, X: np.ndarray, Y: np.ndarray, regularization: float) -> np.ndarray:
    """W minimising sum ||Y w - W X w||^2 + reg ||W||^2 over windows w, from M = sum w w'."""
    XX = X @ M @ X.T
    XY = X @ M @ Y.T
    scale = max(float(np.trace(XX)) / len(XX), 1e-12)
    solution = np.linalg.solve(XX + regularization * scale * np.eye(len(XX)), XY)
    return np.asarray(solution.T)


class SubspaceModel:
    """A linear information state, its dynamics and observation map (module docstring).

    Args:
        obs_dim: The observation's size.
        control_dim: The action's size.
        past: p, the steps of history in the window.
        future: f, the steps of future the subspace is chosen to predict.
        rank_tol: Singular values below ``rank_tol`` times the largest are dropped.
        max_dim: At most this many latent dimensions (default: the window's size).
        regularization: Ridge strength, relative to the mean variance of the regressors.
        control_pad: The action assumed before an episode's first step (the trainers pass the
            task's target action).

    Raises:
        ValueError: For a window or tolerance out of range.
    """

    def __init__(
        self,
        obs_dim: int,
        control_dim: int,
        past: int = 3,
        future: int = 3,
        rank_tol: float = 1e-2,
        max_dim: int | None = None,
        regularization: float = 1e-6,
        control_pad: Any = None,
    ) -> None:
        for name, value in (("past", past), ("future", future)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}.")
        if not 0 < rank_tol < 1:
            raise ValueError(f"rank_tol must be in (0, 1), got {rank_tol!r}; e.g. 1e-2.")
        if not regularization >= 0:
            raise ValueError(f"regularization must be >= 0, got {regularization!r}.")
        self.obs_dim, self.control_dim = int(obs_dim), int(control_dim)
        self.past, self.future = int(past), int(future)
        self.rank_tol = float(rank_tol)
        self.regularization = float(regularization)
        self.layout = _Layout(self.obs_dim, self.control_dim, self.past, self.future)
        self.max_dim = self.layout.h if max_dim is None else int(max_dim)
        self.control_pad = (
            np.zeros(self.control_dim) if control_pad is None else np.asarray(control_pad, float)
        )
        self.moments = np.zeros((self.layout.size, self.layout.size))
        self.n_windows = 0
        self.singular_values = np.zeros(0)
        self.projection = np.zeros((0, self.layout.h))  # phi = P (h - h_mean)
        self.h_mean = np.zeros(self.layout.h)
        self.A = self.B = self.c = self.C = self.d = np.zeros((0, 0))

    @property
    def latent_dim(self) -> int:
        """n, the information state's size (0 before the first update)."""
        return len(self.projection)

    @property
    def state_dim(self) -> int:
        """The observation's size (what the other models call their state's)."""
        return self.obs_dim

    @property
    def window_size(self) -> int:
        """The history window's length (what :class:`HistoryController` acts on)."""
        return self.layout.h

    # ------------------------------------------------------------------ data
    def _windows(
        self,
        x: np.ndarray,
        u: np.ndarray,
        x_next: np.ndarray,
        steps: np.ndarray,
        need_future: bool = True,
    ) -> np.ndarray:
        """The window vectors of every episode in these rows.

        With ``need_future=False`` only one step ahead is needed (the online loss).
        """
        out = [np.zeros((0, self.layout.size))]
        for part in segments(x, x_next, steps):
            z = np.vstack([x[part], x_next[part][-1:]])
            out.append(self.layout.windows(z, u[part], self.control_pad, need_future))
        return np.vstack(out)

    def update(self, x: Any, u: Any, x_next: Any, t: Any) -> None:
        """Add a round's transitions (observations, actions, next observations, steps); refit.

        Raises:
            ValueError: For arrays of other sizes than the model's.
        """
        x, u, x_next, steps = self._check(x, u, x_next, t)
        w = self._windows(x, u, x_next, steps)
        self.moments += w.T @ w
        self.n_windows += len(w)
        if self.n_windows > 0:
            self._fit()

    def _check(
        self, x: Any, u: Any, x_next: Any, t: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        x = np.asarray(x, float).reshape(-1, self.obs_dim)
        x_next = np.asarray(x_next, float).reshape(-1, self.obs_dim)
        u = np.asarray(u, float).reshape(-1, self.control_dim)
        steps = np.asarray(t, np.int64).reshape(-1)
        if not len(x) == len(u) == len(x_next) == len(steps):
            raise ValueError(
                f"a subspace model learns from (observation {self.obs_dim}, action "
                f"{self.control_dim}, next observation, step) rows of one length each; got "
                f"{len(x)}, {len(u)}, {len(x_next)}, {len(steps)}."
            )
        return x, u, x_next, steps

    # ------------------------------------------------------------------ fit
    def _fit(self) -> None:
        L, M, reg = self.layout, self.moments / self.n_windows, self.regularization
        eye = np.eye(L.size)
        regressors = np.vstack([eye[: L.h], eye[L.u], eye[-1:]])
        Theta = _ridge(M, regressors, eye[L.F], reg)
        L_h = Theta[:, : L.h]
        mean = M[-1, :-1]
        h_mean = mean[: L.h]
        cov_h = M[: L.h, : L.h] - np.outer(h_mean, h_mean)
        values, vectors = np.linalg.eigh((cov_h + cov_h.T) / 2)
        root = (vectors * np.sqrt(np.clip(values, 0, None))) @ vectors.T
        U, s, _ = np.linalg.svd(L_h @ root, full_matrices=False)
        keep = int(np.sum(s > self.rank_tol * max(s[0], 1e-300)))
        n = max(1, min(keep, self.max_dim))
        P = U[:, :n].T @ L_h
        self.singular_values, self.projection, self.h_mean = s, P, h_mean
        # phi_t = P h_t - P h_mean; phi_{t+1} = P S w - P h_mean; both are maps of w.
        to_phi = np.hstack([P, np.zeros((n, L.size - L.h - 1)), -(P @ h_mean)[:, None]])
        to_next = P @ L.shift() - np.hstack([np.zeros((n, L.size - 1)), (P @ h_mean)[:, None]])
        action = eye[L.u.start : L.u.start + L.na]
        dynamics = _ridge(M, np.vstack([to_phi, action, eye[-1:]]), to_next, reg)
        self.A, self.B, self.c = dynamics[:, :n], dynamics[:, n : n + L.na], dynamics[:, -1]
        observation = _ridge(M, np.vstack([to_phi, eye[-1:]]), eye[: L.nz], reg)
        self.C, self.d = observation[:, :n], observation[:, -1]

    # ------------------------------------------------------------------ use
    def latent(self, h: np.ndarray) -> np.ndarray:
        """Phi of history windows ``(N, window_size)``."""
        return np.asarray((h - self.h_mean) @ self.projection.T)

    def prediction_error(self, x: Any, u: Any, x_next: Any, t: Any) -> float:
        """The online loss: the mean ||z_{t+1} - C (A phi_t + B a_t + c) - d||^2 on these rows.

        ``nan`` before the first update or for no rows.
        """
        x, u, x_next, steps = self._check(x, u, x_next, t)
        if self.latent_dim == 0 or len(x) == 0:
            return float("nan")
        w = self._windows(x, u, x_next, steps, need_future=False)
        L = self.layout
        phi = self.latent(w[:, : L.h])
        a = w[:, L.u.start : L.u.start + L.na]
        z_next = w[:, L.F.start : L.F.start + L.nz]
        predicted = (phi @ self.A.T + a @ self.B.T + self.c) @ self.C.T + self.d
        return float(np.mean(np.sum((z_next - predicted) ** 2, axis=1)))

    def controller(self, task: ControlTask) -> HistoryController:
        """LQR in the latent model for the task's observation cost (module docstring, 4).

        Raises:
            ValueError: Before the first update, or for a task whose target moves.
            numpy.linalg.LinAlgError: If the Riccati equation has no stabilising solution.
        """
        if self.latent_dim == 0:
            raise ValueError("the subspace model has seen no data: update() it first.")
        if not task.stationary:
            raise ValueError(
                "subspace identification solves a stationary LQR (a constant target, as "
                "hover's); this task's target moves."
            )
        n = self.latent_dim
        Q = self.C.T @ task.state_cost @ self.C
        Q = (Q + Q.T) / 2 + 1e-9 * max(float(np.trace(Q)), 1e-12) * np.eye(n)
        z_ref, u_ref = task.x_ref[0], task.u_ref[0]
        h_ref = np.concatenate([np.tile(z_ref, self.past), np.tile(u_ref, self.past)])
        phi_ref = self.latent(h_ref[None])[0]
        latent_task = ControlTask(
            Q, task.control_cost, np.tile(phi_ref, (2, 1)), u_ref[None], task.low, task.high
        )
        x_s, u_s = steady_state(self.A, self.B, self.c, latent_task)
        K = dlqr(self.A, self.B, Q, task.control_cost)[0]
        gains = K @ self.projection
        offset = u_s + K @ x_s + gains @ self.h_mean
        return HistoryController(
            AffineController(gains, offset, task.low, task.high),
            self.obs_dim,
            self.control_dim,
            self.past,
            self.control_pad,
        )

    # ------------------------------------------------------------------ files
    def to_arrays(self) -> dict[str, np.ndarray]:
        """The settings and the statistics (the fit is recomputed from them)."""
        return {
            "sizes": np.array([self.obs_dim, self.control_dim, self.past, self.future]),
            "max_dim": np.array(self.max_dim),
            "rank_tol": np.array(self.rank_tol),
            "regularization": np.array(self.regularization),
            "control_pad": self.control_pad,
            "moments": self.moments,
            "n_windows": np.array(self.n_windows),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> SubspaceModel:
        """The model of :meth:`to_arrays`."""
        obs_dim, control_dim, past, future = (int(v) for v in arrays["sizes"])
        model = cls(
            obs_dim,
            control_dim,
            past,
            future,
            float(arrays["rank_tol"]),
            int(arrays["max_dim"]),
            float(arrays["regularization"]),
            arrays["control_pad"],
        )
        if arrays["moments"].shape != model.moments.shape:
            raise ValueError(f"the saved statistics are {arrays['moments'].shape}, not windows.")
        model.moments = np.array(arrays["moments"], dtype=np.float64)
        model.n_windows = int(arrays["n_windows"])
        if model.n_windows:
            model._fit()
        return model
