"""Kart racing from an egocentric image: ``DaggerGym/Kart-v0`` (reference Figure 7)."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dagger_gym.envs.kart.camera import Camera
from dagger_gym.envs.kart.task import KartRace, RaceConfig
from dagger_gym.envs.kart.track import Track, make_track

__all__ = ["IMAGE_SIZE", "KartEnv", "build_race"]

IMAGE_SIZE = (25, 19)
"""The reference's image size, (width, height): 25 columns, 19 rows."""


def build_race(
    n_karts: int,
    track_seed: int = 0,
    image_size: Sequence[int] = IMAGE_SIZE,
    grayscale: bool = False,
    track_length: float = 1000.0,
    road_width: float = 8.0,
    **rules: Any,
) -> KartRace:
    """The race of ``n_karts`` karts, its arguments checked (shared by the single and batched env).

    Args:
        n_karts: How many karts.
        track_seed: The track.
        image_size: The camera image's (width, height).
        grayscale: One channel instead of RGB.
        track_length: The lap's length (metres).
        road_width: The road's width (metres).
        **rules: :class:`~dagger_gym.envs.kart.task.RaceConfig`'s fields.

    Raises:
        ValueError: For a bad image size, track or rule, naming the argument.
    """
    if len(image_size) != 2 or min(int(v) for v in image_size) < 2:
        raise ValueError(
            f"image_size is (width, height) with both >= 2, e.g. (25, 19); got {image_size!r}."
        )
    unknown = set(rules) - set(RaceConfig.__dataclass_fields__)
    if unknown:
        raise TypeError(f"Unknown Kart argument(s) {sorted(unknown)}.")
    config = RaceConfig(**rules)
    if isinstance(config.max_steps, bool) or int(config.max_steps) < 1:
        raise ValueError(f"max_steps must be a positive integer, got {config.max_steps!r}.")
    if not config.steering_noise >= 0:
        raise ValueError(f"steering_noise must be >= 0, got {config.steering_noise!r}.")
    track: Track = make_track(int(track_seed), float(track_length), float(road_width))
    camera = Camera(track, int(image_size[0]), int(image_size[1]), grayscale, n_karts)
    return KartRace(track, camera, config, n_karts)


class KartEnv(gym.Env[np.ndarray, np.ndarray]):
    """Steer a kart around a closed track at fixed speed, seeing only a small image of the road.

    ## Description

    The kart racing task of the DAgger paper (Ross, Gordon & Bagnell, AISTATS 2011, §5.1,
    Figure 7; Super Tux Kart there), on a track of our own: a closed, smooth road generated from
    ``track_seed``, with bends of varying sharpness, a dashed centre line, red and white kerbs at
    its edges and grass around. There are no walls: a kart that leaves the road falls, and is put
    back on the centre line ``respawn_distance`` (10) metres behind the fall point, so that a
    fall costs time. The kart drives at a fixed 5 m/s; the policy only steers, at 5 Hz, from an
    egocentric camera image. The expert sees the true pose; a learner sees only pixels, and one
    trained on the expert's trajectories alone drifts to where it has never seen the road.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: the steering command, positive to the left; +-1 is full lock
    (a 6 m turn radius). Commands are clipped to [-1, 1]; Gaussian noise of standard deviation
    ``steering_noise`` (0.1) is added to the executed steering, clipped again.

    ## Observation Space

    ``Box(0, 255, (height, width, channels), uint8)``: the image of a camera on the kart, 3.5 m
    up, pitched 35 degrees down, 70 degrees wide, looking along the kart's heading: the road from
    about 2 m to 24 m ahead. The default ``image_size=(25, 19)`` is the reference's: 25 columns
    (width) by 19 rows (height), so the array is (19, 25, 3); row 0 is the farthest ground.
    ``grayscale=True`` gives one luminance channel, (19, 25, 1).

    ## Rewards

    The progress along the centre line in units of a step's length: about 1 per step on the
    road, and minus the respawn distance (in steps) at a fall. ``info["falls"]`` counts the
    episode's falls; ``info["fell"]`` says whether this step ended in one.

    ## Starting State

    A random point of the track (uniform along the lap), up to 1 m off the centre line, heading
    along the road with a small error. The episode's steering noise is drawn at the start too.

    ## Episode End

    Terminated when the kart completes one lap from its starting point; truncated at
    ``max_steps`` (2000) steps. A lap without falls takes 1,000 steps on the default 1,000 m
    track. At the end ``info["task_metrics"]`` is ``{"falls_per_lap": falls / laps, "weight":
    laps}``, ``laps`` being the fraction of a lap covered (1 for a completed lap, at least 0.001),
    so that the weighted mean over episodes is total falls over total laps.

    ## Arguments

    - ``track_seed``: the track (its shape and texture); default 0.
    - ``image_size``: ``(width, height)``, default ``(25, 19)``.
    - ``grayscale``: one channel instead of RGB.
    - ``max_steps``, ``steering_noise``, ``respawn_distance``, ``min_turn_radius``, ``speed``,
      ``period``, ``lookahead`` (the expert's), ``start_offset``, ``start_heading_noise``: see
      :class:`~dagger_gym.envs.kart.task.RaceConfig`.
    - ``track_length`` (1000 m) and ``road_width`` (8 m).
    - ``render_mode``: ``"rgb_array"`` (the whole track from above with the kart and what its
      camera sees, beside the enlarged camera image) or ``"human"`` (the same in a window).

    The expert is privileged: ``env.unwrapped.expert_action()`` is pure pursuit on the centre
    line from the true pose. ``get_state()``/``set_state()`` clone and restore the kart, its
    episode's noise and the random generator. A batched version of N karts stepped by one numpy
    call: ``gymnasium.make_vec("DaggerGym/Kart-v0", num_envs=N,
    vectorization_mode="vector_entry_point")``, and for SB3 and the trainers
    :class:`~dagger_gym.envs.kart.vector.KartVecEnv`.

    ## Version History

    - v0: Initial version.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 5}

    def __init__(
        self,
        track_seed: int = 0,
        image_size: Sequence[int] = IMAGE_SIZE,
        grayscale: bool = False,
        max_steps: int = 2000,
        steering_noise: float = 0.1,
        track_length: float = 1000.0,
        road_width: float = 8.0,
        render_mode: Literal["rgb_array", "human"] | None = None,
        **rules: Any,
    ) -> None:
        """Create the env; see the class docstring's Arguments section."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be 'rgb_array', 'human' or None, got {render_mode!r}."
            )
        self.race = build_race(
            1, track_seed, image_size, grayscale, track_length, road_width,
            max_steps=max_steps, steering_noise=steering_noise, **rules,
        )  # fmt: skip
        self.track = self.race.track
        self.render_mode = render_mode
        camera = self.race.camera
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(
            0, 255, shape=(camera.height, camera.width, camera.channels), dtype=np.uint8
        )
        self._done = True
        self._renderer: Any = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a lap at a random point of the track.

        Args:
            seed: Seeds ``np_random``.
            options: None (no options are taken).

        Returns:
            The first image and ``{"falls": 0, "fell": False, "lap_fraction": 0.0}``.

        Raises:
            ValueError: For any option.
        """
        super().reset(seed=seed)
        if options:
            raise ValueError(f"Kart takes no reset options, got {sorted(options)}.")
        self.race.start(0, self.np_random)
        self._done = False
        if self.render_mode == "human":
            self.render()
        return self.race.observe()[0], {"falls": 0, "fell": False, "lap_fraction": 0.0}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Steer for one period (0.2 s).

        Args:
            action: The steering command, shape (1,) (a scalar is accepted).

        Returns:
            Observation, reward, terminated (the lap is complete), truncated (the step limit)
            and info (see the class docstring).

        Raises:
            RuntimeError: Before the first reset or after the episode's end.
            ValueError: If the action is not one finite number.
        """
        if self._done:
            raise RuntimeError(
                "step() needs a lap in progress: call reset() first, and again after each "
                "episode's end."
            )
        steering = np.asarray(action, dtype=np.float64).reshape(-1)
        if steering.shape != (1,) or not np.isfinite(steering[0]):
            raise ValueError(
                f"An action is one finite steering command in [-1, 1], shape (1,); got {action!r}."
            )
        race = self.race
        rewards, fell, terminated, truncated = race.step(steering)
        done_lap, out_of_time = bool(terminated[0]), bool(truncated[0])
        info: dict[str, Any] = {
            "falls": int(race.falls[0]),
            "fell": bool(fell[0]),
            "lap_fraction": race.lap_fraction(0),
        }
        if done_lap or out_of_time:
            self._done = True
            info["task_metrics"] = race.task_metrics(0)
        if self.render_mode == "human":
            self.render()
        return race.observe()[0], float(rewards[0]), done_lap, out_of_time, info

    def expert_action(self) -> np.ndarray:
        """The privileged expert: pure pursuit on the centre line from the true pose, shape (1,).

        Raises:
            RuntimeError: Before the first reset.
        """
        self.race.require_started()
        return self.race.expert_actions().astype(np.float32)

    def get_state(self) -> dict[str, Any]:
        """A copy of everything that decides the env's future, for :meth:`set_state`."""
        return {
            "kart": self.race.get_kart(0),
            "done": self._done,
            "rng_state": copy.deepcopy(self.np_random.bit_generator.state),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state` (of this env or one built the same way).

        Raises:
            ValueError: If the state does not fit this env.
        """
        if not isinstance(state, dict) or set(state) != {"kart", "done", "rng_state"}:
            raise ValueError("set_state() takes a dict returned by KartEnv.get_state().")
        self.race.set_kart(0, state["kart"])
        try:
            self.np_random.bit_generator.state = copy.deepcopy(state["rng_state"])
        except (TypeError, ValueError, KeyError) as error:
            raise ValueError(
                f"The state's random generator does not fit this env's ({error}); restore "
                "states only into an env built the same way."
            ) from error
        self._done = bool(state["done"])

    def render(self) -> np.ndarray | None:
        """The frame (``"rgb_array"``: returned; ``"human"``: shown in a window), else None."""
        if self.render_mode is None:
            return None
        from dagger_gym.envs.kart.render import KartRenderer

        if self._renderer is None:
            self._renderer = KartRenderer(self.track, self.race.camera)
        race = self.race
        frame = self._renderer.frame(
            race.positions[0], race.headings[0], race.observe()[0], int(race.falls[0])
        )
        if self.render_mode == "human":
            self._renderer.show(frame, self.metadata["render_fps"])
            return None
        return frame

    def close(self) -> None:
        """Close the window of ``"human"`` mode, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
