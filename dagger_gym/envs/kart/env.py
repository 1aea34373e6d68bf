"""Kart racing from an egocentric image: ``DaggerGym/Kart-v0`` (reference Figure 7)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dagger_gym.envs.arguments import check_flag, check_integer, check_number, check_size
from dagger_gym.envs.cloning import GENERATOR_KEY, generator_state, restore_generator_state
from dagger_gym.envs.kart.camera import Camera
from dagger_gym.envs.kart.steering import SteeringActions
from dagger_gym.envs.kart.task import MAX_STEPS, KartRace, RaceConfig
from dagger_gym.envs.kart.track import (
    MIN_BEND_RADIUS,
    ROAD_WIDTH,
    TRACK_LENGTH,
    Track,
    make_track,
)
from dagger_gym.info_keys import TASK_METRICS_KEY

__all__ = ["IMAGE_SIZE", "KartEnv", "build_race"]

IMAGE_SIZE = (25, 19)
"""The reference's image size, (width, height): 25 columns, 19 rows."""
_STATE_KEYS = frozenset({"kart", "done", GENERATOR_KEY})


def build_race(
    n_karts: int,
    track_seed: int = 0,
    image_size: Sequence[int] = IMAGE_SIZE,
    grayscale: bool = False,
    track_length: float = TRACK_LENGTH,
    road_width: float = ROAD_WIDTH,
    min_bend_radius: float = MIN_BEND_RADIUS,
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
        min_bend_radius: The tightest bend's radius on the centre line (metres).
        **rules: :class:`~dagger_gym.envs.kart.task.RaceConfig`'s fields.

    Raises:
        ValueError: For a bad image size, track or rule, naming the argument and what it takes.
        TypeError: For an argument the kart does not take.
    """
    width, height = check_size("image_size", image_size, 2, "(width, height), e.g. (25, 19)")
    unknown = set(rules) - set(RaceConfig.__dataclass_fields__)
    if unknown:
        raise TypeError(f"Unknown Kart argument(s) {sorted(unknown)}.")
    config = RaceConfig(**_checked_rules(rules))
    track: Track = make_track(
        check_integer("track_seed", track_seed, 0),
        check_number("track_length", track_length, positive=True),
        check_number("road_width", road_width, positive=True),
        check_number("min_bend_radius", min_bend_radius, positive=True),
    )
    camera = Camera(track, width, height, check_flag("grayscale", grayscale), n_karts)
    return KartRace(track, camera, config, n_karts)


_POSITIVE_RULES = ("speed", "period", "min_turn_radius", "lookahead")
"""The rules that must be > 0 (the others are >= 0, and ``max_steps`` an integer >= 1)."""


def _checked_rules(rules: dict[str, Any]) -> dict[str, Any]:
    """``RaceConfig``'s fields of ``rules``, each checked, as ints and floats."""
    checked: dict[str, Any] = {}
    for name, value in rules.items():
        if name == "max_steps":
            checked[name] = check_integer(name, value, 1)
        elif name in _POSITIVE_RULES:
            checked[name] = check_number(name, value, positive=True)
        else:
            checked[name] = check_number(name, value, minimum=0.0)
    return checked


class KartEnv(gym.Env[np.ndarray, np.ndarray]):
    """Steer a kart around a closed track at fixed speed, seeing only a small image of the road.

    ## Description

    The kart racing task of the DAgger paper (Ross, Gordon & Bagnell, AISTATS 2011, §5.1,
    Figure 7; Super Tux Kart there), on a track of our own: a closed, smooth road generated from
    ``track_seed``, 4 m wide, with bends of varying sharpness down to a 6 m radius, a dashed
    centre line, red and white kerbs at its edges, and grass strewn with landmarks (trees, rocks,
    sand, water, flowers: discs of 1 to 4 m) around; the asphalt's shade changes every 20 m.
    There are no walls: a kart that leaves the road falls, and is put back on the centre line
    ``respawn_distance`` (2) metres behind the fall point, heading along the road. The kart
    drives at a fixed 8 m/s; the policy only steers, at 5 Hz, from an egocentric camera image.
    The expert sees the true pose; a learner sees only pixels.

    Why it shows compounding errors, as the game does (measured with a ridge regression on the
    pixels, lambda 1e-3, one lap of about 1,000 samples per round, falls per lap on 8 to 10
    fixed laps): the expert's laps are clean (no executed-steering noise, a start at most
    0.25 m off the centre line and aligned with it), so supervised learning never sees a
    recovery; the landmarks and shades make the image vary along the lap as a game's scenery
    does, so a linear map fitted on the racing line alone leans on *where* the kart is rather
    than on where the road edges are, and steers wrongly once it drifts off the line (heading
    wrong, off-centre: images the expert never produced); the narrow road, the tight bends and
    the speed make a drift a fall within a few steps. Supervised learning then falls 2 to 4
    times a lap however many laps it gets, while DAgger, labelling the learner's own drifts,
    reaches 0 within a few rounds. Each lever was needed: with the earlier defaults (8 m road,
    12 m bends, 5 m/s, steering noise 0.1, 1 m start offsets, plain grass) supervised learning
    fell 0 times a lap from the first lap; without the landmarks (4 m road, 6 m bends, 8 m/s,
    no noise) it fell 0.6 times a lap after one lap and 0.1 after ten, because the road edges
    are then the only features that vary; with 1 m start offsets it learned from the starts'
    recoveries (3.6 falls a lap after one lap, 1.7 after ten). A respawn 10 m behind the fall
    let a learner that fails a bend from the centre line fall there forever (219 falls in half
    a lap); 2 m behind, every fall is followed by progress, so falls per lap stay finite. The
    pure-pursuit expert still never falls (0 falls in 20 laps on tracks 0 to 3).

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: the steering command, positive to the left; +-1 is full lock
    (a 6 m turn radius). Commands are clipped to [-1, 1]; Gaussian noise of standard deviation
    ``steering_noise`` (default 0) is added to the executed steering, clipped again.
    ``discrete_steering=K`` makes it ``Discrete(K)``: action ``k`` steers ``-1 + 2 k / (K - 1)``
    (for learners that need a finite set of actions, such as SEARN's cost-sensitive
    classifiers); the expert's label is then the value nearest its command. The discrete task
    is easier for a linear learner: a ridge classifier over 7 values (the argmax of one score
    per value) steers decisively where the ridge regression hedges toward the mean steering of
    similar images, and supervised learning on it fell 1.2 and 0 times a lap after one lap and
    0 after two (seeds 0, 1), so compare methods on the same action space.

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

    A random point of the track (uniform along the lap), up to ``start_offset`` (0.25) metres
    off the centre line, heading along the road with an error of standard deviation
    ``start_heading_noise`` (0) radians. The episode's steering noise is drawn at the start too.

    ## Episode End

    Terminated when the kart completes one lap from its starting point; truncated at ``max_steps``
    (2000) steps, which the id registers as ``max_episode_steps`` (so ``gymnasium.make``'s
    ``TimeLimit`` ends the same step; a longer episode needs both: ``gymnasium.make(id, max_steps=n,
    max_episode_steps=n)``). A lap without falls takes 1,000 steps on the default 1,600 m track. At
    the end ``info["task_metrics"]`` is ``{"falls_per_lap": falls / laps, "weight": laps}``,
    ``laps`` being the fraction of a lap covered (1 for a completed lap, at least 0.001), so that
    the weighted mean over episodes is total falls over total laps.

    ## Arguments

    - ``track_seed``: the track (its shape and texture); default 0.
    - ``image_size``: ``(width, height)``, default ``(25, 19)``.
    - ``grayscale``: one channel instead of RGB.
    - ``max_steps``, ``steering_noise``, ``respawn_distance``, ``min_turn_radius``, ``speed``,
      ``period``, ``lookahead`` (the expert's), ``start_offset``, ``start_heading_noise``: see
      :class:`~dagger_gym.envs.kart.task.RaceConfig`.
    - ``track_length`` (1600 m), ``road_width`` (4 m, kerbs included) and ``min_bend_radius``
      (6 m: the tightest bend's radius on the centre line, at least ``road_width``).
    - ``discrete_steering``: None (continuous steering) or the number of steering values.
    - ``render_mode``: ``"rgb_array"`` (the whole track from above with the kart and what its
      camera sees, beside the enlarged camera image) or ``"human"`` (the same in a window).

    The expert is privileged: ``env.unwrapped.expert_action()`` is pure pursuit on the centre
    line from the true pose. ``get_state()``/``set_state()`` clone and restore the kart, its
    episode's noise and the random generator. A batched version of N karts stepped by one numpy
    call: ``gymnasium.make_vec("DaggerGym/Kart-v0", num_envs=N,
    vectorization_mode="vector_entry_point")``, and for SB3 and the trainers
    ``dagger_gym.envs.kart.KartVecEnv.make(N)`` (:class:`~dagger_gym.envs.kart.vector.KartVecEnv`).

    ## Version History

    - v0: Initial version (its defaults were set before release so that supervised learning
      shows the compounding errors of the reference's Figure 7, see the Description).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 5}
    task_metric_keys: tuple[str, ...] = ("falls_per_lap", "weight")
    """The keys of ``info["task_metrics"]`` at an episode's end."""
    smoke_test_kwargs: ClassVar[dict[str, Any]] = {"max_steps": 40}
    """Arguments for short episodes that need no external data (the registry-wide tests)."""

    def __init__(
        self,
        track_seed: int = 0,
        image_size: Sequence[int] = IMAGE_SIZE,
        grayscale: bool = False,
        max_steps: int = MAX_STEPS,
        steering_noise: float = 0.0,
        track_length: float = TRACK_LENGTH,
        road_width: float = ROAD_WIDTH,
        min_bend_radius: float = MIN_BEND_RADIUS,
        discrete_steering: int | None = None,
        render_mode: Literal["rgb_array", "human"] | None = None,
        **rules: Any,
    ) -> None:
        """Create the env; see the class docstring's Arguments section."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be 'rgb_array', 'human' or None, got {render_mode!r}."
            )
        self.race = build_race(
            1, track_seed, image_size, grayscale, track_length, road_width, min_bend_radius,
            max_steps=max_steps, steering_noise=steering_noise, **rules,
        )  # fmt: skip
        self.track = self.race.track
        self.render_mode = render_mode
        camera = self.race.camera
        self.steering_actions = SteeringActions(discrete_steering)
        self.action_space = self.steering_actions.space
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
            action: The steering command, shape (1,) (a scalar is accepted); with
                ``discrete_steering``, the index of a steering value.

        Returns:
            Observation, reward, terminated (the lap is complete), truncated (the step limit)
            and info (see the class docstring).

        Raises:
            RuntimeError: Before the first reset or after the episode's end.
            ValueError: If the action is not one finite number (or not a valid index).
        """
        if self._done:
            raise RuntimeError(
                "step() needs a lap in progress: call reset() first, and again after each "
                "episode's end."
            )
        steering = self.steering_actions.steering(action, 1)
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
            info[TASK_METRICS_KEY] = race.task_metrics(0)
        if self.render_mode == "human":
            self.render()
        return race.observe()[0], float(rewards[0]), done_lap, out_of_time, info

    def expert_action(self) -> np.ndarray:
        """The privileged expert: pure pursuit on the centre line from the true pose.

        Returns:
            The steering command, shape (1,); with ``discrete_steering``, the index of the
            steering value nearest it (a scalar).

        Raises:
            RuntimeError: Before the first reset.
        """
        self.race.require_started()
        return self.steering_actions.actions(self.race.expert_actions())[0]

    def get_state(self) -> dict[str, Any]:
        """A copy of everything that decides the env's future, for :meth:`set_state`."""
        return {
            "kart": self.race.get_kart(0),
            "done": self._done,
            GENERATOR_KEY: generator_state(self.np_random),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state` (of this env or one built the same way).

        Raises:
            ValueError: If the state does not fit this env.
        """
        if not isinstance(state, dict) or set(state) != _STATE_KEYS:
            raise ValueError("set_state() takes a dict returned by KartEnv.get_state().")
        self.race.set_kart(0, state["kart"])
        restore_generator_state(self.np_random, state[GENERATOR_KEY])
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
            race.positions[0], race.headings[0], race.observe()[0], int(race.falls[0]),
            race.lap_fraction(0),
        )  # fmt: skip
        if self.render_mode == "human":
            self._renderer.show(frame, self.metadata["render_fps"])
            return None
        return frame

    def close(self) -> None:
        """Close the window of ``"human"`` mode, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
