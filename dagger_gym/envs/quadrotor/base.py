"""What the quadrotor tasks share: the simulation, argument checks, cloning and rendering."""

from __future__ import annotations

import copy
import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from dagger_gym.envs.cloning import GENERATOR_KEY, generator_state, restore_generator_state
from dagger_gym.envs.quadrotor.sim import QuadrotorSim

__all__ = ["QuadrotorBase", "check_positive", "check_steps"]


def check_positive(name: str, value: object) -> float:
    """``value`` as a float > 0, or a ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{name} must be a number > 0, got {value!r}.")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}.")
    return float(value)


def check_steps(name: str, value: object, minimum: int = 1) -> int:
    """``value`` as an int >= ``minimum``, or a ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}.")
    return int(value)


class QuadrotorBase(gym.Env[np.ndarray, np.ndarray]):
    """The quadrotor's episode bookkeeping; subclasses say what the task is.

    Subclasses set ``self.sim``, the spaces and ``task_metric_keys``, and implement
    ``reset``, ``step``, ``_observe``, ``_task_state``/``_restore_task`` (their own Python
    state, for cloning) and ``_draw`` (with :mod:`~dagger_gym.envs.quadrotor.render`).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 50}
    smoke_test_kwargs: ClassVar[dict[str, Any]] = {}
    """Arguments for short episodes that need no external data (the registry-wide tests)."""
    task_metric_keys: tuple[str, ...]
    """The keys of ``info["task_metrics"]`` at an episode's end (set by each task)."""
    sim: QuadrotorSim

    def _init_common(self, max_steps: object, render_mode: str | None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}.")
        self.render_mode = render_mode
        self.max_steps = check_steps("max_steps", max_steps)
        self.steps = 0
        self._done = True

    def _require_running(self) -> None:
        if self._done:
            raise RuntimeError(
                "step() needs an episode in progress: call reset() first, and again after each "
                "episode's end."
            )

    def _check_action(self, action: Any) -> np.ndarray:
        values = np.asarray(action, dtype=float).reshape(-1)
        if values.shape != self.action_space.shape or not np.all(np.isfinite(values)):
            raise ValueError(
                f"The action must be {self.action_space.shape[0]} finite numbers (the action "
                f"space is {self.action_space}), got {action!r}."
            )
        return np.clip(values, -1.0, 1.0)

    def _task_state(self) -> dict[str, Any]:
        raise NotImplementedError

    def _restore_task(self, state: dict[str, Any]) -> None:
        raise NotImplementedError

    def get_state(self) -> dict[str, Any]:
        """Everything that decides the future, for :meth:`set_state`.

        MuJoCo's integration state, the trees, the task's Python state (step count, targets,
        planner) and the random generator.
        """
        return {
            "sim": self.sim.get_state(),
            "task": copy.deepcopy(self._task_state()),
            "steps": self.steps,
            "done": self._done,
            GENERATOR_KEY: generator_state(self.np_random),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state` (of this env or one built the same way).

        Raises:
            ValueError: If the state does not fit this env.
        """
        keys = {"sim", "task", "steps", "done", GENERATOR_KEY}
        if not isinstance(state, dict) or set(state) != keys:
            raise ValueError(
                f"set_state() takes a dict returned by {type(self).__name__}.get_state()."
            )
        self.sim.set_state(state["sim"])
        self._restore_task(copy.deepcopy(state["task"]))
        restore_generator_state(self.np_random, state[GENERATOR_KEY])
        self.steps = int(state["steps"])
        self._done = bool(state["done"])

    def _draw(self) -> np.ndarray:
        raise NotImplementedError

    def render(self) -> np.ndarray | None:
        """A top-down numpy drawing (``"rgb_array"``), else None."""
        if self.render_mode is None:
            return None
        return self._draw()
