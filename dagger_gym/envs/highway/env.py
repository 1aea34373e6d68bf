"""Driving among highway traffic with meta-actions: ``DaggerGym/Highway-v0`` (on highway-env)."""

from __future__ import annotations

import copy
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

try:
    from highway_env.envs.common.graphics import EnvViewer
    from highway_env.envs.highway_env import HighwayEnvFast
except ImportError as error:  # the optional extra is not installed
    raise ImportError(
        f"DaggerGym/Highway-v0 runs on highway-env, which is not installed ({error}); install "
        'it with: pip install "dagger-gym[highway]"'
    ) from error

from dagger_gym.envs.arguments import check_number
from dagger_gym.envs.cloning import GENERATOR_KEY, generator_state, restore_generator_state
from dagger_gym.envs.highway.expert import IDMMobilExpert
from dagger_gym.envs.highway.observation import FEATURES, FastKinematicObservation
from dagger_gym.info_keys import TASK_METRICS_KEY

__all__ = ["HighwayEnv"]

_STATE_KEYS = frozenset({"simulation", "speeds", "started", GENERATOR_KEY})


class _Simulation(HighwayEnvFast):
    # highway-env's fast highway with the numpy kinematics observation in place of pandas.
    def define_spaces(self) -> None:
        super().define_spaces()
        options = {k: v for k, v in self.config["observation"].items() if k != "type"}
        self.observation_type = FastKinematicObservation(self, **options)
        self.observation_space = self.observation_type.space()


class HighwayEnv(gym.Env[np.ndarray, np.int64]):
    """Change lanes and speed among highway traffic, with highway-env's meta-actions.

    ## Description

    The ``highway-fast-v0`` task of highway-env (Leurent, 2018): the ego vehicle drives on a
    straight three-lane highway among 20 vehicles that follow the IDM car-following model and
    the MOBIL lane-change model, and should drive fast without hitting anyone. This is
    highway-env's fastest configuration: the simulation runs at 5 Hz (not 15), decisions are
    taken at 1 Hz, only the ego vehicle's collisions are checked, nothing is rendered unless
    asked, and the kinematics observation is computed with numpy (the same array as
    highway-env's, which builds pandas frames at every step).

    ## Action Space

    ``Discrete(5)``, highway-env's ``DiscreteMetaAction``: 0 ``LANE_LEFT``, 1 ``IDLE``,
    2 ``LANE_RIGHT``, 3 ``FASTER``, 4 ``SLOWER``. Speed actions move the cruise set-point
    among 20, 25 and 30 m/s; a low-level controller tracks the lane and the set-point.

    ## Observation Space

    ``Box(-1, 1, (5 * observed_vehicles,), float32)``: highway-env's kinematics observation
    flattened row by row; each row is ``presence, x, y, vx, vy`` of a vehicle, the ego vehicle
    first (absolute coordinates), then its closest neighbours ahead or alongside (relative to
    the ego vehicle), then zero rows. Positions are scaled by ±200 m (x) and ±the road's width
    (y), velocities by ±80 m/s, and clipped to [-1, 1].

    ## Rewards

    highway-env's, in [0, 1] per step: 0.4 x the forward speed scaled from [20, 30] m/s to
    [0, 1], plus 0.1 in the rightmost lane (less in the others), normalised; 0 on a collision.

    ## Starting State

    The ego vehicle at 25 m/s in a random lane, the traffic at random positions and speeds
    ahead of it, all drawn from the env's random generator.

    ## Episode End

    The episode terminates when the ego vehicle collides, and is truncated after ``duration``
    seconds (30 decisions by default, which the id registers as ``max_episode_steps``; a longer
    episode needs both: ``gymnasium.make(id, duration=n, max_episode_steps=n)``). At its end
    ``info["task_metrics"]`` holds ``"collisions"`` (1.0 if the episode ended in a collision, else
    0.0; one collision ends an episode, so the sum over episodes counts collisions) and
    ``"mean_speed"`` (the ego vehicle's mean forward speed over the episode's decisions, m/s). Every
    ``info`` holds ``"speed"``, ``"crashed"`` and highway-env's ``"rewards"`` terms.

    ## Arguments

    - ``lanes_count`` (3), ``vehicles_count`` (20), ``vehicles_density`` (1.0) and
      ``duration`` (30 s): the traffic scene, as in ``highway-fast-v0``.
    - ``observed_vehicles`` (5): rows of the observation, the ego vehicle included.
    - ``render_mode``: ``"rgb_array"`` (highway-env's top-down view drawn offscreen with
      pygame, 600x150) or ``"human"`` (its window), or None.

    The expert is privileged: ``env.unwrapped.expert_action()`` applies IDM and MOBIL, the
    traffic's own models, to the ego vehicle's true state
    (:class:`~dagger_gym.envs.highway.expert.IDMMobilExpert`). ``get_state()`` /
    ``set_state()`` clone and restore the whole simulation: road, vehicles, the random
    generator and the episode's counters.

    ## Version History

    - v0: Initial version (``highway-fast-v0``'s configuration; highway-env 1.11, also 1.12).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 2}
    task_metric_keys: tuple[str, ...] = ("collisions", "mean_speed")
    """The keys of ``info["task_metrics"]`` at an episode's end."""
    smoke_test_kwargs: ClassVar[dict[str, Any]] = {"duration": 5, "vehicles_count": 5}
    """Arguments for short episodes that need no external data (the registry-wide tests):
    highway-env runs at about 70 steps/s, so 5-decision episodes among 5 vehicles."""

    def __init__(
        self,
        lanes_count: int = 3,
        vehicles_count: int = 20,
        vehicles_density: float = 1.0,
        duration: float = 30.0,
        observed_vehicles: int = 5,
        render_mode: Literal["rgb_array", "human"] | None = None,
    ) -> None:
        """Create the env; see the class docstring's Arguments section."""
        for name, value, low in (
            ("lanes_count", lanes_count, 1),
            ("vehicles_count", vehicles_count, 0),
            ("observed_vehicles", observed_vehicles, 1),
        ):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {value!r}.")
        vehicles_density = check_number("vehicles_density", vehicles_density, positive=True)
        duration = check_number("duration", duration, positive=True)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got "
                f"{render_mode!r}."
            )
        self.render_mode = render_mode
        config = {
            "lanes_count": int(lanes_count),
            "vehicles_count": int(vehicles_count),
            "vehicles_density": float(vehicles_density),
            "duration": float(duration),
            "observation": {"type": "Kinematics", "vehicles_count": int(observed_vehicles)},
            "action": {"type": "DiscreteMetaAction"},
            # Offscreen drawing needs no display; "human" opens highway-env's window.
            "offscreen_rendering": render_mode != "human",
        }
        self._sim = _Simulation(config=config, render_mode=render_mode)
        self.action_space = spaces.Discrete(5)
        size = int(observed_vehicles) * len(FEATURES)
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float32)
        self.expert = IDMMobilExpert()
        self._started = False
        self._speeds: list[float] = []

    def _forward_speed(self) -> float:
        vehicle = self._sim.vehicle
        return float(vehicle.speed * np.cos(vehicle.heading))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode: a new traffic scene drawn from the env's random generator.

        Args:
            seed: Seeds the random generator of the simulation.
            options: Not used; must be None or empty.

        Returns:
            The first observation and highway-env's info (``speed``, ``crashed``, ``rewards``).

        Raises:
            ValueError: For any option.
        """
        super().reset(seed=seed)
        if options:
            raise ValueError(f"DaggerGym/Highway-v0 takes no reset options, got {sorted(options)}.")
        obs, info = self._sim.reset(seed=seed)
        self._started = True
        self._speeds = []
        return obs.reshape(-1), self._info(info)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Take one meta-action for one second (five simulation steps).

        Args:
            action: A meta-action index, 0..4.

        Returns:
            Observation, reward, terminated (a collision), truncated (the time limit) and info
            (with ``task_metrics`` at the episode's end).

        Raises:
            RuntimeError: Before the first reset.
            ValueError: If ``action`` is not an index 0..4.
        """
        if not self._started:
            raise RuntimeError("step() needs an episode in progress: call reset() first.")
        index = np.asarray(action)
        if index.size != 1 or index.dtype.kind not in "iu" or not 0 <= int(index) < 5:
            raise ValueError(
                f"An action is a meta-action index 0..4 (Discrete(5)), got {action!r}; pass an "
                "int such as env.action_space.sample()."
            )
        obs, reward, terminated, truncated, info = self._sim.step(int(index))
        self._speeds.append(self._forward_speed())
        info = self._info(info)
        if terminated or truncated:
            info[TASK_METRICS_KEY] = {
                "collisions": float(self._sim.vehicle.crashed),
                "mean_speed": float(np.mean(self._speeds)),
            }
        return obs.reshape(-1), float(reward), bool(terminated), bool(truncated), info

    @staticmethod
    def _info(info: dict[str, Any]) -> dict[str, Any]:
        return {
            "speed": float(info["speed"]),
            "crashed": bool(info["crashed"]),
            "rewards": {name: float(value) for name, value in info.get("rewards", {}).items()},
        }

    def expert_action(self) -> int:
        """The privileged expert: IDM/MOBIL's meta-action for the ego vehicle's true state.

        Raises:
            RuntimeError: Before the first reset.
        """
        if not self._started:
            raise RuntimeError("expert_action() needs an episode in progress: call reset() first.")
        return self.expert(self._sim.vehicle, self._sim.road)

    def get_state(self) -> dict[str, Any]:
        """A snapshot of everything that decides the future, for :meth:`set_state`.

        highway-env's own deep copy of its env (without the viewer) holds the road, every
        vehicle, the random generator the road shares with the env, the clock and the config;
        the generator's state is also under the generator key, as every dagger-gym env has it.
        """
        return {
            "simulation": copy.deepcopy(self._sim),
            "speeds": tuple(self._speeds),
            "started": self._started,
            GENERATOR_KEY: generator_state(self._sim.np_random),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a snapshot from :meth:`get_state`; a snapshot may be restored many times.

        Raises:
            ValueError: If ``state`` is not a snapshot of an env built with the same arguments.
        """
        if not isinstance(state, dict) or set(state) != _STATE_KEYS:
            raise ValueError("set_state() takes a dict returned by HighwayEnv.get_state().")
        simulation = state["simulation"]
        if not isinstance(simulation, _Simulation) or simulation.config != self._sim.config:
            raise ValueError(
                "This state does not fit this env: restore states only into an env built with "
                "the same arguments as the one that produced them."
            )
        viewer = self._sim.viewer
        self._sim = copy.deepcopy(simulation)
        self._sim.render_mode = self.render_mode
        if viewer is not None:
            # Keep the window or surface; it draws whichever simulation it points at.
            viewer.env = self._sim
            self._sim.viewer = viewer
        # In place: the road and the simulation share this generator.
        restore_generator_state(self._sim.np_random, state[GENERATOR_KEY])
        self._speeds = list(state["speeds"])
        self._started = bool(state["started"])

    def render(self) -> np.ndarray | None:
        """The top-down view as an RGB array (``"rgb_array"``); draws the window in ``"human"``.

        Raises:
            RuntimeError: Before the first reset.
        """
        if self.render_mode is None:
            return None
        if not self._started:
            raise RuntimeError("render() needs an episode in progress: call reset() first.")
        if self._sim.viewer is None and self.render_mode == "rgb_array":
            viewer = EnvViewer(self._sim)
            # highway-env draws nothing when SDL_VIDEODRIVER is "dummy", which is how headless
            # processes run pygame; an offscreen surface needs no display, so draw anyway.
            viewer.enabled = True
            self._sim.viewer = viewer
        frame = self._sim.render()
        # The next step would otherwise draw (and discard) every intermediate simulation frame.
        self._sim.enable_auto_render = False
        return frame

    def close(self) -> None:
        """Close highway-env's window; offscreen surfaces are dropped without quitting pygame.

        highway-env's viewer calls ``pygame.quit()``, which would also close other pygame
        windows of the process; only the window of ``"human"`` mode is closed that way.
        """
        if self.render_mode == "human":
            self._sim.close()
        else:
            self._sim.viewer = None
        super().close()
