"""The controller of a learned information state: affine in the history window (§5.2).

:class:`~dagger_gym.sysid.subspace.SubspaceModel` learns ``phi = P (h - mean h)`` of the window
``h_t = [z_t, ..., z_{t-p+1}, a_{t-1}, ..., a_{t-p}]`` and solves LQR in phi, so the controller
is affine in the window. :class:`HistoryController` runs it as SB3's recurrent policies run:
the window travels in ``state``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.sysid.controllers import AffineController

__all__ = ["HistoryController"]


class HistoryController:
    """An affine controller of the history window: SB3-style recurrent (reference §5.2).

    ``a_t = clip(-K h_t + k)`` with ``h_t = [z_t, ..., z_{t-p+1}, a_{t-1}, ..., a_{t-p}]``, the
    actions being the ones it sent (clipped). :meth:`predict` follows SB3's recurrent policies:
    ``state`` is each env's window without its newest observation, returned for the next call;
    ``episode_start`` (or ``state=None``) restarts it from the observation and the target
    action. Calling the controller as ``controller(obs, t)`` (the trainers' collectors and
    tests) keeps one window itself, restarted whenever ``t`` is 0 or does not follow the last.

    Args:
        affine: The affine controller over windows.
        obs_dim: The observation's size.
        control_dim: The action's size.
        past: p.
        control_pad: The action assumed before the first step.
    """

    def __init__(
        self,
        affine: AffineController,
        obs_dim: int,
        control_dim: int,
        past: int,
        control_pad: Any,
    ) -> None:
        self.affine = affine
        self.obs_dim, self.control_dim, self.past = int(obs_dim), int(control_dim), int(past)
        self.control_pad = np.asarray(control_pad, dtype=np.float64).reshape(self.control_dim)
        self.state_size = (self.past - 1) * self.obs_dim + self.past * self.control_dim
        if affine.K.shape[2] != self.obs_dim + self.state_size:
            raise ValueError(
                f"the gains act on windows of {affine.K.shape[2]} values, not "
                f"{self.obs_dim + self.state_size}."
            )
        self._state: np.ndarray | None = None
        self._last_t = -1

    def initial_state(self, obs: np.ndarray) -> np.ndarray:
        """The window part before an episode's first step, per env ``(n_envs, state_size)``."""
        obs = np.atleast_2d(obs)
        n_envs = len(obs)
        return np.hstack(
            [np.tile(obs, (1, self.past - 1)), np.tile(self.control_pad, (n_envs, self.past))]
        )

    def _window(self, obs: np.ndarray, state: np.ndarray) -> np.ndarray:
        z_part = (self.past - 1) * self.obs_dim
        return np.hstack([obs, state[:, :z_part], state[:, z_part:]])

    def _next_state(self, window: np.ndarray, actions: np.ndarray) -> np.ndarray:
        z_keep = window[:, : (self.past - 1) * self.obs_dim]
        hz = self.past * self.obs_dim
        a_keep = window[:, hz : hz + (self.past - 1) * self.control_dim]
        return np.hstack([z_keep, actions, a_keep])

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """SB3's recurrent ``predict``: the actions (float32) and the windows to pass back.

        Raises:
            ValueError: For observations or a state of the wrong size.
        """
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs.reshape(1, -1) if single else obs
        if batch.ndim != 2 or batch.shape[1] != self.obs_dim:
            raise ValueError(
                f"This controller acts on observations of {self.obs_dim} values (one, or a "
                f"batch (n_envs, {self.obs_dim})), got an array of shape {obs.shape}."
            )
        fresh = self.initial_state(batch)
        if state is None:
            windows_state = fresh
        else:
            windows_state = np.asarray(state, dtype=np.float64).reshape(len(batch), -1)
            if windows_state.shape[1] != self.state_size:
                raise ValueError(
                    f"state holds {windows_state.shape[1]} values per env, not "
                    f"{self.state_size}: pass back the state predict() returned, or None."
                )
        if episode_start is not None:
            restart = np.asarray(episode_start, dtype=bool).reshape(len(batch), 1)
            windows_state = np.where(restart, fresh, windows_state)
        window = self._window(batch, windows_state)
        actions = self.affine(window)
        new_state = self._next_state(window, actions)
        return (actions[0] if single else actions).astype(np.float32), new_state

    def __call__(self, obs: Any, t: Any = 0) -> np.ndarray:
        """One env's action at step ``t``, keeping the window between calls (class docstring)."""
        restart = int(t) == 0 or int(t) != self._last_t + 1 or self._state is None
        actions, self._state = self.predict(obs, None if restart else self._state)
        self._last_t = int(t)
        return np.asarray(actions, dtype=np.float64)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The gains and the window's layout."""
        return {
            **self.affine.to_arrays(),
            "sizes": np.array([self.obs_dim, self.control_dim, self.past]),
            "control_pad": self.control_pad,
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> HistoryController:
        """The controller of :meth:`to_arrays`."""
        obs_dim, control_dim, past = (int(v) for v in arrays["sizes"])
        return cls(
            AffineController.from_arrays(arrays), obs_dim, control_dim, past, arrays["control_pad"]
        )
