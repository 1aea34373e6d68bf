"""Controllers solved in a learned model: OPTIMALCONTROLSOLVER of Algorithms 4.3 and 4.4.

Every controller is time-varying affine, u_t = clip(-K_t x + k_t) (a time-invariant one has
T = 1), so that one class runs, saves and loads them all:

- a constant target (hover) and a time-invariant model: infinite-horizon LQR
  (:func:`dagger_gym.control.dlqr`) on the model linearised at the target. The model's affine
  term means the target is not, in general, a fixed point of the *model*; the controller first
  finds the model's steady state (x_s, u_s) nearest the target in the task's cost (the
  equality-constrained QP min dx'Q dx + du'R du s.t. x_s = A x_s + B u_s + c, solved by its KKT
  system in the least-squares sense), then regulates about it: u = u_s - K (x - x_s). With the
  true linearisation (c = x_ref - A x_ref - B u_ref) this is the expert's u_ref - K (x - x_ref).
- a time-varying model or target (the funnel): finite-horizon time-varying LQR
  (:func:`dagger_gym.control.tvlqr`) along the task's targets, with the model's (A_t, B_t, c_t)
  (the affine term enters the Riccati recursion, so no steady state is needed).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from dagger_gym.control import dlqr, tvlqr
from dagger_gym.sysid.models import DynamicsModel

__all__ = ["AffineController", "ControlTask", "solve_controller"]


class AffineController:
    """u_t = clip(-K_t x + k_t, low, high); steps past the last use the last gains.

    Args:
        K: Gains, (T, m, n) or (m, n).
        k: Offsets, (T, m) or (m,).
        low: Lower action bounds (default none).
        high: Upper action bounds (default none).
    """

    def __init__(self, K: Any, k: Any, low: Any | None = None, high: Any | None = None) -> None:
        K = np.asarray(K, dtype=np.float64)
        k = np.asarray(k, dtype=np.float64)
        self.K = K[None] if K.ndim == 2 else K
        self.k = k[None] if k.ndim == 1 else k
        if self.K.ndim != 3 or self.k.shape != self.K.shape[:2]:
            raise ValueError(
                f"K must be (T, m, n) and k (T, m) with the same T and m, got {K.shape}, {k.shape}."
            )
        m = self.K.shape[1]
        self.low = np.full(m, -np.inf) if low is None else np.asarray(low, dtype=np.float64)
        self.high = np.full(m, np.inf) if high is None else np.asarray(high, dtype=np.float64)

    @property
    def horizon(self) -> int:
        """T, the number of distinct gains (1 for a stationary controller)."""
        return len(self.K)

    def __call__(self, obs: Any, t: Any = 0) -> np.ndarray:
        """The action(s) for observation(s) ``obs`` at time step(s) ``t``."""
        obs = np.asarray(obs, dtype=np.float64)
        n = self.K.shape[2]
        if obs.ndim not in (1, 2) or obs.shape[-1] != n:
            raise ValueError(
                f"This controller acts on states of {n} values: pass one state of shape "
                f"({n},) or a batch of shape (n_envs, {n}), got an array of shape {obs.shape}."
            )
        single = obs.ndim == 1
        batch = obs.reshape(1, -1) if single else obs
        steps = np.minimum(
            np.broadcast_to(np.asarray(t, dtype=np.int64), (len(batch),)), self.horizon - 1
        )
        actions = -np.einsum("bij,bj->bi", self.K[steps], batch) + self.k[steps]
        actions = np.clip(actions, self.low, self.high)
        return actions[0] if single else actions

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """SB3's ``predict``: ``state`` is each env's time step (pass it back, as for an RNN).

        Returns:
            The actions (float32) and the next time steps.
        """
        obs = np.asarray(observation, dtype=np.float64)
        n_envs = 1 if obs.ndim == 1 else len(obs)
        steps = (
            np.zeros(n_envs, dtype=np.int64)
            if state is None
            else np.array(state, dtype=np.int64).reshape(n_envs)
        )
        if episode_start is not None:
            steps = np.where(np.asarray(episode_start, dtype=bool).reshape(n_envs), 0, steps)
        actions = self(obs, steps if obs.ndim > 1 else steps[0])
        return actions.astype(np.float32), steps + 1

    def to_arrays(self) -> dict[str, np.ndarray]:
        """K, k and the bounds."""
        return {"K": self.K, "k": self.k, "low": self.low, "high": self.high}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> AffineController:
        """The controller of :meth:`to_arrays`."""
        return cls(arrays["K"], arrays["k"], arrays["low"], arrays["high"])


@dataclass
class ControlTask:
    """The known cost C and targets of the task (Algorithm 4.3's inputs besides the model).

    Attributes:
        state_cost: Q, weight of (x - x_ref(t)).
        control_cost: R, weight of (u - u_ref(t)).
        x_ref: Targets, (T + 1, n).
        u_ref: Target controls, (T, m).
        low: Action lower bounds.
        high: Action upper bounds.
    """

    state_cost: np.ndarray
    control_cost: np.ndarray
    x_ref: np.ndarray
    u_ref: np.ndarray
    low: np.ndarray
    high: np.ndarray

    @property
    def horizon(self) -> int:
        """T."""
        return len(self.u_ref)

    @property
    def stationary(self) -> bool:
        """Whether the target is the same at every step (hover)."""
        return bool(
            np.allclose(self.x_ref, self.x_ref[0]) and np.allclose(self.u_ref, self.u_ref[0])
        )

    @classmethod
    def from_env(
        cls, env: gym.Env[Any, Any], state_cost: Any = None, control_cost: Any = None
    ) -> ControlTask:
        """Read the targets (``target(t)``, ``horizon``) and the cost of a dagger-gym control task.

        Args:
            env: The env (its ``unwrapped`` provides ``horizon``, ``target(t)`` and, unless both
                matrices are given, ``cost_matrices() -> (Q, R)``).
            state_cost: Q, to override the env's.
            control_cost: R, to override the env's.

        Raises:
            TypeError: If the env lacks ``horizon``/``target`` or the cost, saying what to pass.
        """
        task = env.unwrapped
        if not hasattr(task, "target") or not hasattr(task, "horizon"):
            raise TypeError(
                f"{type(task).__name__} is not a control task (it has no target(t) and "
                "horizon): system identification plans in a learned model toward known "
                "targets, as on DaggerGym/HelicopterHover-v0 or DaggerGym/HelicopterFunnel-v0; "
                "for a finite MDP use OptimisticSysID."
            )
        if state_cost is None or control_cost is None:
            Q_env, R_env = _env_cost(task)
            state_cost = Q_env if state_cost is None else state_cost
            control_cost = R_env if control_cost is None else control_cost
        horizon = int(task.horizon)
        refs = [task.target(t) for t in range(horizon)]
        x_ref = np.array([np.asarray(r[0], dtype=np.float64) for r in refs])
        u_ref = np.array([np.asarray(r[1], dtype=np.float64) for r in refs])
        x_ref = np.vstack([x_ref, _terminal_target(task, horizon, x_ref[-1])])
        space = env.action_space
        low, high = (space.low, space.high) if isinstance(space, gym.spaces.Box) else (None, None)
        Q = np.asarray(state_cost, dtype=np.float64)
        R = np.asarray(control_cost, dtype=np.float64)
        n, m = x_ref.shape[1], u_ref.shape[1]
        if Q.shape != (n, n) or R.shape != (m, m):
            raise ValueError(
                f"state_cost must be ({n}, {n}) and control_cost ({m}, {m}), got {Q.shape}, "
                f"{R.shape}."
            )
        return cls(Q, R, x_ref, u_ref, np.asarray(low, float), np.asarray(high, float))


def _env_cost(task: Any) -> tuple[np.ndarray, np.ndarray]:
    """(Q, R) of the env, from its ``cost_matrices()`` (the helicopter's, in observation terms)."""
    if not hasattr(task, "cost_matrices"):
        raise TypeError(
            f"{type(task).__name__} has no cost_matrices(): pass state_cost=Q and control_cost=R, "
            "the quadratic cost the controller is solved for."
        )
    Q, R = task.cost_matrices()
    return np.asarray(Q, dtype=np.float64), np.asarray(R, dtype=np.float64)


def _terminal_target(task: Any, horizon: int, last: np.ndarray) -> np.ndarray:
    """x_ref(T), where the last step aims; the last target if the task stops at T - 1."""
    try:
        return np.asarray(task.target(horizon)[0], dtype=np.float64)[None]
    except (IndexError, ValueError):
        return last[None]


def steady_state(
    A: np.ndarray, B: np.ndarray, c: np.ndarray, task: ControlTask
) -> tuple[np.ndarray, np.ndarray]:
    """The model's fixed point (x_s, u_s) nearest (x_ref, u_ref) in the task's cost.

    Solves min dx'Q dx + du'R du s.t. (A - I) dx + B du = -r, with r = A x_ref + B u_ref + c -
    x_ref the model's one-step drift at the target, through its KKT system (least squares, so a
    constraint the model cannot meet is met as closely as possible).
    """
    x_ref, u_ref = task.x_ref[0], task.u_ref[0]
    n, m = len(x_ref), len(u_ref)
    drift = A @ x_ref + B @ u_ref + c - x_ref
    M = np.hstack([A - np.eye(n), B])
    H = np.zeros((n + m, n + m))
    H[:n, :n], H[n:, n:] = task.state_cost, task.control_cost
    kkt = np.block([[H, M.T], [M, np.zeros((n, n))]])
    rhs = np.concatenate([np.zeros(n + m), -drift])
    solution = np.linalg.lstsq(kkt, rhs, rcond=None)[0]
    return x_ref + solution[:n], u_ref + solution[n : n + m]


def solve_controller(model: DynamicsModel, task: ControlTask) -> AffineController:
    """The optimal controller of ``task`` in ``model`` (see the module docstring).

    Raises:
        numpy.linalg.LinAlgError: If the Riccati equation has no stabilising solution (the
            trainers then fall back to the finite-horizon solution).
    """
    if not model.time_varying and task.stationary:
        A, B, c = model.linearize(0, task.x_ref[0], task.u_ref[0])
        x_s, u_s = steady_state(A, B, c, task)
        try:
            K = dlqr(A, B, task.state_cost, task.control_cost)[0]
        except (ValueError, np.linalg.LinAlgError):
            return _finite_horizon(model, task, first_gain_only=True)
        if not np.all(np.isfinite(K)):
            return _finite_horizon(model, task, first_gain_only=True)
        return AffineController(K, u_s + K @ x_s, task.low, task.high)
    return _finite_horizon(model, task)


def _finite_horizon(
    model: DynamicsModel, task: ControlTask, first_gain_only: bool = False
) -> AffineController:
    T = task.horizon
    lin = [model.linearize(t, task.x_ref[t], task.u_ref[t]) for t in range(T)]
    A = np.array([a for a, _, _ in lin])
    B = np.array([b for _, b, _ in lin])
    c = np.array([cc for _, _, cc in lin])
    Q, R = task.state_cost, task.control_cost
    K, k, _, _ = tvlqr(A, B, Q, R, Qf=Q, c=c, x_ref=task.x_ref, u_ref=task.u_ref)
    if first_gain_only:  # a stationary task whose Riccati equation failed: receding horizon
        K, k = K[:1], k[:1]
    return AffineController(K, k, task.low, task.high)
