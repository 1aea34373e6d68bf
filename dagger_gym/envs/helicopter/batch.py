"""N helicopters stepped by one numpy call, for the system-identification trainers' rollouts."""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.envs.cloning import GENERATOR_KEY, generator_state, restore_generator_state
from dagger_gym.envs.helicopter.dynamics import advance
from dagger_gym.envs.helicopter.env import ERROR_BOUNDS, MIN_ATTITUDE_COSINE, check_noise_scale
from dagger_gym.envs.helicopter.expert import expert_for_task, observed_linearization
from dagger_gym.envs.helicopter.model import encode
from dagger_gym.envs.helicopter.start import (
    check_start_step,
    check_states,
    observation_size,
    start_states,
)
from dagger_gym.envs.helicopter.tasks import FAILURE_STEP_COST, FUNNEL_REVOLUTION_TIME, make_task
from dagger_gym.info_keys import TASK_METRICS_KEY

__all__ = ["HelicopterBatch"]


class HelicopterBatch:
    """``n`` helicopters on one task, stepped together: the same code as ``HelicopterEnv``.

    All copies share the step counter (one episode each, started by :meth:`reset`). A copy that
    fails is frozen: its observation stays the failing one, its later costs are 0 and its
    ``terminated`` stays True. With the same seed, ``HelicopterBatch(1, ...)`` reproduces
    ``HelicopterEnv`` reset with that seed step by step (the noise is drawn as ``(n, 6)``
    standard normals per step from ``numpy.random.default_rng(seed)``).

    Args:
        n: How many helicopters.
        task: ``"hover"`` or ``"funnel"``.
        noise_scale: Multiplies the noise's innovations.
        delay: Control delay in steps.
        seed: Seeds the noise (``None``: fresh entropy).
        wind: ``(north, east)`` m/s.
        horizon: Steps per episode (the task's default if None).
        observe_pending: With a delay, whether the observations hold the pending controls (as
            ``HelicopterEnv``'s argument; the expert sees them either way).
        revolution_time: The funnel's seconds per revolution (as ``HelicopterEnv``'s).

    Attributes:
        obs: ``(n, 12 + 4 delay)`` the Markov states in observation coordinates (the pending
            controls included even when hidden from the returned observations).

    Raises:
        ValueError: For a bad ``n`` or any bad task argument, naming it.
    """

    def __init__(
        self,
        n: int,
        task: str = "hover",
        noise_scale: float = 1.0,
        delay: int = 0,
        seed: int | None = None,
        wind: tuple[float, float] = (0.0, 0.0),
        horizon: int | None = None,
        observe_pending: bool = True,
        revolution_time: float = FUNNEL_REVOLUTION_TIME,
    ) -> None:
        if not isinstance(observe_pending, (bool, np.bool_)):
            raise ValueError(f"observe_pending must be True or False, got {observe_pending!r}.")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n must be a positive integer (helicopters), got {n!r}.")
        self.n = int(n)
        self.task = make_task(task, horizon, delay, wind, revolution_time)
        self.noise_scale = check_noise_scale(noise_scale)
        self.observe_pending = bool(observe_pending)
        self.observation_size = observation_size(self.task, self.observe_pending)
        self.horizon = self.task.horizon
        self.delay = self.task.delay
        self.expert = expert_for_task(self.task)
        self.rng = np.random.default_rng(seed)
        self.state = np.zeros((19, self.n))
        self.pending = np.zeros((self.delay, self.n, 4))
        self.t = 0
        self.failed = np.zeros(self.n, dtype=bool)
        self.episode_cost = np.zeros(self.n)
        self.obs = np.zeros((self.n, self.task.size))
        self._started = False

    def _observe(self) -> np.ndarray:
        frames = np.broadcast_to(self.task.frames[self.t], (self.n, 2))
        return encode(self.state.T, np.swapaxes(self.pending, 0, 1), frames)

    def reset(
        self, seed: int | None = None, *, t: int | None = None, states: Any = None
    ) -> np.ndarray:
        """Start every helicopter at the target's start, or at step ``t`` (nu_t, §4.3).

        Args:
            seed: Reseeds the noise (None: the generator goes on).
            t: The start step, ``0 <= t < horizon`` (None: 0); the copies share it and run the
                remaining ``horizon - t`` steps.
            states: Observations to start from at step ``t``, ``(n, d)`` or one ``(d,)`` for
                all, ``d = observation_size`` (hidden pending controls: the target's); None
                starts at the target ``x_ref(t)``. Noise states start at zero either way.

        Returns:
            The observations ``(n, observation_size)``.

        Raises:
            ValueError: For a step outside ``[0, horizon)`` or states of the wrong shape or not
                finite.
        """
        t = 0 if t is None else check_start_step(t, self.horizon)
        if states is not None:
            states = check_states(states, self.observation_size, self.n)
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        physical, pending = start_states(self.task, t, states, self.n)
        self.state = np.ascontiguousarray(physical.T)
        self.pending = np.ascontiguousarray(np.swapaxes(pending, 0, 1))
        self.t = t
        self.failed = np.zeros(self.n, dtype=bool)
        self.episode_cost = np.zeros(self.n)
        self.obs = self._observe()
        self._started = True
        return self.obs[:, : self.observation_size].copy()

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Apply (or queue) ``actions`` ``(n, 4)`` for 0.1 s.

        Returns:
            ``(obs (n, observation_size), cost (n,), terminated (n,), info)``; info holds ``"t"``,
            ``"truncated"`` (the horizon is reached), ``"episode_cost"`` (n,) and, at the
            horizon, ``"task_metrics"``: a list of ``{"cost", "failed"}`` per helicopter.

        Raises:
            RuntimeError: Before reset or after the horizon.
            ValueError: For actions of the wrong shape or not finite.
        """
        if not self._started or self.t >= self.horizon:
            raise RuntimeError("step() needs an episode in progress: call reset() first.")
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.n, 4) or not np.all(np.isfinite(actions)):
            raise ValueError(
                f"actions must be finite, of shape ({self.n}, 4); got {actions.shape}."
            )
        actions = np.clip(actions, -1.0, 1.0)
        if self.delay:
            applied = self.pending[0]
            pending = np.concatenate([self.pending[1:], actions[None]])
        else:
            applied, pending = actions, self.pending
        noise = self.rng.standard_normal((self.n, 6)).T if self.noise_scale else None
        stepped = np.array(
            advance(list(self.state), list(applied.T), noise, self.noise_scale, self.task.wind)
        )
        alive = ~self.failed
        self.state = np.where(alive, stepped, self.state)
        self.pending = np.where(alive[None, :, None], pending, self.pending)
        self.t += 1
        t = self.t
        self.obs = self._observe()
        error = self.obs - self.task.x_ref[t]
        cost = (error * error) @ self.task.state_weights + (
            (actions - self.task.u_ref[t - 1]) ** 2
        ) @ self.task.control_weights
        alignment = np.abs(self.task.attitude_ref[t] @ self.state[9:13])
        failing = alive & (
            (alignment < MIN_ATTITUDE_COSINE) | np.any(np.abs(error[:, :9]) > ERROR_BOUNDS, 1)
        )
        cost = np.where(failing, FAILURE_STEP_COST * (self.horizon - t + 1), cost)
        cost = np.where(alive, cost, 0.0)
        self.failed = self.failed | failing
        self.episode_cost = self.episode_cost + cost
        info: dict[str, Any] = {
            "t": t,
            "truncated": t >= self.horizon,
            "episode_cost": self.episode_cost.copy(),
        }
        if t >= self.horizon:
            info[TASK_METRICS_KEY] = [
                {"cost": float(c), "failed": bool(f)}
                for c, f in zip(self.episode_cost, self.failed, strict=True)
            ]
        return self.obs[:, : self.observation_size].copy(), cost, self.failed.copy(), info

    def expert_actions(self) -> np.ndarray:
        """The LQR expert's actions ``(n, 4)`` for the current observations."""
        t = min(self.t, self.horizon - 1)
        return self.expert.actions(t, self.obs)

    def target(self, t: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(x_ref[t], u_ref[t])`` as ``HelicopterEnv.target``."""
        t = self.t if t is None else int(t)
        if not 0 <= t <= self.horizon:
            raise ValueError(f"target(t) takes a step 0 <= t <= {self.horizon}, got {t!r}.")
        x_ref = self.task.x_ref[t, : self.observation_size].copy()
        return x_ref, self.task.u_ref[min(t, self.horizon - 1)].copy()

    def linearize(self, t: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, c)`` as ``HelicopterEnv.linearize``."""
        t = self.t if t is None else int(t)
        if not 0 <= t < self.horizon:
            raise ValueError(f"linearize(t) takes a step 0 <= t < {self.horizon}, got {t!r}.")
        A, B, c = observed_linearization(self.task, self.observe_pending)
        return A[t].copy(), B[t].copy(), c[t].copy()

    def cost_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Q, R)`` as ``HelicopterEnv.cost_matrices``."""
        weights = self.task.state_weights[: self.observation_size]
        return np.diag(weights), np.diag(self.task.control_weights)

    def get_state(self) -> dict[str, Any]:
        """A copy of everything that decides the batch's future, for :meth:`set_state`."""
        return {
            "state": self.state.copy(),
            "pending": self.pending.copy(),
            "t": self.t,
            "failed": self.failed.copy(),
            "episode_cost": self.episode_cost.copy(),
            "started": self._started,
            GENERATOR_KEY: generator_state(self.rng),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state` of a batch built the same way.

        Raises:
            ValueError: If the state does not fit this batch.
        """
        if not isinstance(state, dict) or "state" not in state:
            raise ValueError("set_state() takes a dict returned by HelicopterBatch.get_state().")
        if state["state"].shape != self.state.shape or state["pending"].shape != (
            self.delay,
            self.n,
            4,
        ):
            raise ValueError("This state comes from a batch of another size or delay.")
        restore_generator_state(self.rng, state[GENERATOR_KEY])
        self.state = state["state"].copy()
        self.pending = state["pending"].copy()
        self.t = int(state["t"])
        self.failed = state["failed"].copy()
        self.episode_cost = state["episode_cost"].copy()
        self._started = bool(state["started"])
        self.obs = self._observe()
