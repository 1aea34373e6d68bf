"""A side-scrolling platformer with a planning expert: ``DaggerGym/Platformer-v0``."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dagger_gym.envs.cloning import GENERATOR_KEY, generator_state, restore_generator_state
from dagger_gym.envs.platformer.features import (
    N_ACTIONS_KEPT,
    N_FRAMES,
    FeatureMaker,
    action_bits,
    enemy_bits,
    observation_size,
    state_bits,
)
from dagger_gym.envs.platformer.physics import (
    DEAD,
    DONE,
    FINISHED,
    State,
    advance,
    initial_state,
)
from dagger_gym.envs.platformer.planner import ACTIONS, BeamPlanner
from dagger_gym.envs.platformer.render import draw_view
from dagger_gym.envs.platformer.stage import SUBUNITS, TILE_UNITS, Stage, generate_stage
from dagger_gym.info_keys import TASK_METRICS_KEY

__all__ = ["PlatformerEnv"]

_WEIGHTS = np.array([1, 2, 4, 8], dtype=np.int64)
_STATE_KEYS = frozenset(
    {"config", "stage_seed", "physics", "frames", "actions", "steps", GENERATOR_KEY}
)


def _positive_int(name: str, value: Any, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}.")
    return int(value)


class PlatformerEnv(gym.Env[np.ndarray, np.ndarray]):
    """Run, jump and stomp to the end of a generated stage, as in the reference's Mario task.

    ## Description

    The Super Mario Bros experiment of the DAgger paper (Ross, Gordon & Bagnell, AISTATS 2011,
    §5.2, Figure 8) on stages generated from a seed and a difficulty: ground with gaps,
    raised platforms, pipes, stairs and rows of blocks, and walking enemies that kill on
    contact unless stomped from above. A tile is 16 distance units (one Mario tile is 16
    pixels); the goal is ``stage_length`` units from the start (4,000 by default, 250 tiles;
    the reference's stages are about 4,200-4,300). The physics
    (:mod:`~dagger_gym.envs.platformer.physics`) are exact integer tile physics, not pymunk:
    pymunk's space copy alone takes 9.3 ms, over the planner's whole budget per label.

    ## Action Space

    ``MultiBinary(4)``: the buttons left, right, jump, speed (run), held for one decision
    (1/5 s, the reference's 5 Hz; 4 physics ticks of 1/20 s). Left and right together cancel.
    A jump needs the ground and a fresh press (release jump to jump again); holding it longer
    jumps higher (up to about 4 tiles).

    With ``discrete_buttons=True`` the action space is ``Discrete(8)`` instead: the 8 button
    combinations the planner searches (:data:`~dagger_gym.envs.platformer.planner.ACTIONS`:
    right+speed, right+speed+jump, right, right+jump, none, jump, left, left+jump), for the
    trainers that need Discrete actions (SEARN, AggreVaTe). The other 8 of the 16 combinations
    add nothing (left+right cancel; speed only matters when moving), and the expert never
    presses them, so its labels are the same in both spaces.

    ## Observation Space

    ``Box(0, 1, (4 * 4 * grid_size**2 + 24 + 7,), uint8)``, a flat binary vector (the
    reference's features, for one linear SVM per button): the ``grid_size`` x ``grid_size``
    cells around the player (one cell per tile, the player's at ``grid_size // 2``, row 0 at
    the top) with the channels solid, enemy, pit and goal, for the last 4 decisions (oldest
    first; channel-major within a frame); then the last 6 actions (most recent first, 4 bits
    each); then the player's state: on ground, can jump, moving right, moving left, rising,
    falling, running. The default ``grid_size=11`` (the reference's 22x22 is
    ``grid_size=22``: 7,775 features against 1,967). With ``enemy_features=True`` 27 more
    bits follow: the nearest living enemy ahead at half a tile's resolution (its offset, and
    which way it walks: :func:`~dagger_gym.envs.platformer.features.enemy_bits`), which the
    tile grid places only to the tile; the zoo's platformer entries turn it on.

    ## Rewards

    The distance gained in the step, in tiles (distance units / 16); no penalty for dying
    (the episode ends, which forfeits the rest of the stage).

    ## Starting State

    A new stage at every reset, its seed drawn from ``np_random`` (or fixed by
    ``stage_seed``, or ``reset(options={"stage_seed": s})``); the player stands two tiles from
    the start, with no enemy within 12 tiles.

    ## Episode End

    Terminated on death (touching an enemy other than by stomping it, or falling into a pit) or on
    reaching the goal; truncated after ``max_steps`` decisions (300 = the reference's 60 s), which
    the id registers as ``max_episode_steps`` (a longer episode needs both: ``gymnasium.make(id,
    max_steps=n, max_episode_steps=n)``). Every ``info`` holds ``"distance"`` (units, 0 to
    ``stage_length``), ``"finished"`` and ``"dead"``; the last one also ``"task_metrics":
    {"distance", "finished"}``.

    ## Arguments

    - ``difficulty``: 1 (the reference's) or more: wider gaps, more and faster enemies,
      enemies on platforms, stepping stones.
    - ``stage_length``: the goal's distance in units (default 4000; tests use short stages).
    - ``grid_size``: cells per side of the observation's grid (default 11).
    - ``max_steps``: decisions before truncation (default 300).
    - ``stage_seed``: play this one stage at every reset (default None: a new stage each time).
    - ``planner_depth``, ``planner_beam_width``: the expert's search (default 6 and 4).
    - ``planner_slack``: decisions of margin in the expert's timing (default 1: it jumps one
      decision before the last moment; 0 for the plain beam search, see
      :class:`~dagger_gym.envs.platformer.planner.BeamPlanner`).
    - ``discrete_buttons``: ``Discrete(8)`` button combinations instead of ``MultiBinary(4)``.
    - ``enemy_features``: append the nearest enemy's bits to the observation (default False:
      the reference's features only).
    - ``render_mode``: ``"rgb_array"`` (the view around the player, 224 x 384) or None.

    The expert is privileged: ``env.unwrapped.expert_action()`` is the beam-search planner's
    (:mod:`~dagger_gym.envs.platformer.planner`) buttons at the true state.
    ``get_state()``/``set_state()`` clone and restore the env (stage, physics, the observation's
    history, step count, random generator).

    ## Version History

    - v0: Initial version (``discrete_buttons`` and ``enemy_features`` added before the first
      release).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 5}
    task_metric_keys: tuple[str, ...] = ("distance", "finished")
    """The keys of ``info["task_metrics"]`` at an episode's end."""
    smoke_test_kwargs: ClassVar[dict[str, Any]] = {"stage_length": 400, "max_steps": 40}
    """Arguments for short episodes that need no external data (the registry-wide tests)."""

    def __init__(
        self,
        difficulty: int = 1,
        stage_length: int = 4000,
        grid_size: int = 11,
        max_steps: int = 300,
        stage_seed: int | None = None,
        planner_depth: int = 6,
        planner_beam_width: int = 4,
        planner_slack: int = 1,
        discrete_buttons: bool = False,
        render_mode: Literal["rgb_array"] | None = None,
        enemy_features: bool = False,
    ) -> None:
        """Create the env; see the class docstring's Arguments section."""
        self.difficulty = _positive_int("difficulty", difficulty)
        self.stage_length = _positive_int("stage_length", stage_length, 16 * TILE_UNITS)
        self.grid_size = _positive_int("grid_size", grid_size, 3)
        self.max_steps = _positive_int("max_steps", max_steps)
        self.stage_seed = None if stage_seed is None else _positive_int("stage_seed", stage_seed, 0)
        self.planner_depth = _positive_int("planner_depth", planner_depth)
        self.planner_beam_width = _positive_int("planner_beam_width", planner_beam_width)
        self.planner_slack = _positive_int("planner_slack", planner_slack, minimum=0)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}.")
        self.render_mode = render_mode
        if not isinstance(discrete_buttons, (bool, np.bool_)):
            raise ValueError(f"discrete_buttons must be True or False, got {discrete_buttons!r}.")
        self.discrete_buttons = bool(discrete_buttons)
        if not isinstance(enemy_features, (bool, np.bool_)):
            raise ValueError(f"enemy_features must be True or False, got {enemy_features!r}.")
        self.enemy_features = bool(enemy_features)
        self.action_space: spaces.Space[Any] = (
            spaces.Discrete(len(ACTIONS)) if self.discrete_buttons else spaces.MultiBinary(4)
        )
        size = observation_size(self.grid_size, self.enemy_features)
        self.observation_space = spaces.Box(0, 1, shape=(size,), dtype=np.uint8)
        self._stage: Stage | None = None
        self._features: FeatureMaker | None = None
        self._planner: BeamPlanner | None = None
        self._physics: State | None = None
        self._frames: tuple[np.ndarray, ...] = ()
        self._actions: tuple[int, ...] = ()
        self._steps = 0

    @property
    def stage(self) -> Stage:
        """The stage being played (after the first reset)."""
        if self._stage is None:
            raise RuntimeError("The env has no stage yet: call reset() first.")
        return self._stage

    def _load_stage(self, seed: int) -> None:
        if self._stage is not None and self._stage.seed == seed:
            return
        self._stage = generate_stage(seed, self.difficulty, self.stage_length)
        self._features = FeatureMaker(self._stage, self.grid_size)
        self._planner = BeamPlanner(
            self._stage, self.planner_depth, self.planner_beam_width, slack=self.planner_slack
        )

    def _observation(self) -> np.ndarray:
        assert self._physics is not None  # internal: reset() ran
        history = [action_bits(a) for a in self._actions]
        parts = [*self._frames, *history, state_bits(self._physics)]
        if self.enemy_features:
            parts.append(enemy_bits(self.stage, self._physics))
        return np.concatenate(parts)

    def _distance(self) -> float:
        assert self._physics is not None and self._stage is not None  # internal: reset() ran
        if self._physics[6] & FINISHED:
            return float(self.stage_length)
        return min(max(self._physics[0], 0), self._stage.goal_x) / SUBUNITS

    def _info(self) -> dict[str, Any]:
        assert self._physics is not None  # internal: reset() ran
        flags = self._physics[6]
        return {
            "distance": self._distance(),
            "finished": bool(flags & FINISHED),
            "dead": bool(flags & DEAD),
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a stage.

        Args:
            seed: Seeds ``np_random``, which draws the stage seeds.
            options: ``{"stage_seed": s}`` plays stage ``s``.

        Returns:
            The first observation and the info (``distance``, ``finished``, ``dead``,
            ``stage_seed``).

        Raises:
            ValueError: For an unknown option or a negative stage seed.
        """
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"stage_seed"}
        if unknown:
            raise ValueError(
                f"Unknown reset option(s) {sorted(unknown)}; the only one is stage_seed."
            )
        if "stage_seed" in options:
            stage_seed = _positive_int("stage_seed", options["stage_seed"], 0)
        elif self.stage_seed is not None:
            stage_seed = self.stage_seed
        else:
            stage_seed = int(self.np_random.integers(2**31))
        self._load_stage(stage_seed)
        assert self._features is not None  # internal: set by _load_stage
        self._physics = initial_state(self.stage)
        first = self._features.frame(self._physics)
        self._frames = (first,) * N_FRAMES
        self._actions = (0,) * N_ACTIONS_KEPT
        self._steps = 0
        return self._observation(), {**self._info(), "stage_seed": stage_seed}

    def _buttons(self, action: Any) -> int:
        array = np.asarray(action)
        if self.discrete_buttons:
            if array.shape not in ((), (1,)) or not np.issubdtype(array.dtype, np.integer):
                raise ValueError(
                    f"With discrete_buttons=True an action is one integer in [0, {len(ACTIONS)})"
                    f" (an index into planner.ACTIONS), got {action!r}."
                )
            index = int(array.reshape(-1)[0])
            if not 0 <= index < len(ACTIONS):
                raise ValueError(
                    f"With discrete_buttons=True an action is in [0, {len(ACTIONS)}), got {index}."
                )
            return ACTIONS[index]
        if array.shape != (4,) or not np.isin(array, (0, 1)).all():
            raise ValueError(
                f"An action is 4 buttons (left, right, jump, speed), each 0 or 1 "
                f"(MultiBinary(4)), got {action!r}; e.g. env.action_space.sample()."
            )
        return int(array.astype(np.int64) @ _WEIGHTS)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold the buttons for one decision (1/5 s).

        Returns:
            Observation, reward (tiles gained), terminated (dead or finished), truncated
            (after ``max_steps`` decisions) and info (see the class docstring).

        Raises:
            RuntimeError: Before the first reset or after the episode's end.
            ValueError: If ``action`` is not 4 binary buttons (or, with ``discrete_buttons``,
                an index of a button combination).
        """
        physics = self._physics
        if physics is None or physics[6] & DONE or self._steps >= self.max_steps:
            raise RuntimeError(
                "step() needs an episode in progress: call reset() first, and again after "
                "each episode's end."
            )
        assert self._features is not None  # internal: set with the stage
        buttons = self._buttons(action)
        before = self._distance()
        self._physics = advance(physics, buttons, self.stage)
        self._steps += 1
        self._frames = (*self._frames[1:], self._features.frame(self._physics))
        self._actions = (buttons, *self._actions[:-1])
        info = self._info()
        terminated = info["finished"] or info["dead"]
        truncated = not terminated and self._steps >= self.max_steps
        if terminated or truncated:
            info[TASK_METRICS_KEY] = {
                "distance": info["distance"],
                "finished": float(info["finished"]),
            }
        reward = (info["distance"] - before) / TILE_UNITS
        return self._observation(), reward, terminated, truncated, info

    def expert_action(self) -> np.ndarray | int:
        """The planner's buttons at the true state, as a MultiBinary(4) int8 array.

        With ``discrete_buttons=True``, the index of the combination in ``planner.ACTIONS``.

        Raises:
            RuntimeError: Before the first reset.
        """
        if self._physics is None or self._planner is None:
            raise RuntimeError("expert_action() needs an episode in progress: call reset() first.")
        buttons = self._planner.act(self._physics)
        if self.discrete_buttons:
            return ACTIONS.index(buttons)
        return action_bits(buttons).astype(np.int8)

    def get_state(self) -> dict[str, Any]:
        """A snapshot of everything that decides the env's future, for :meth:`set_state`."""
        return {
            "config": (self.difficulty, self.stage_length, self.grid_size, self.max_steps),
            "stage_seed": None if self._stage is None else self._stage.seed,
            "physics": self._physics,
            "frames": tuple(frame.copy() for frame in self._frames),
            "actions": self._actions,
            "steps": self._steps,
            GENERATOR_KEY: generator_state(self.np_random),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state` (of this env or one built the same way).

        Raises:
            ValueError: If the state does not come from an env built with the same arguments.
        """
        config = (self.difficulty, self.stage_length, self.grid_size, self.max_steps)
        if not isinstance(state, dict) or set(state) != _STATE_KEYS or state["config"] != config:
            raise ValueError(
                "set_state() takes a dict returned by PlatformerEnv.get_state() of an env built "
                "with the same difficulty, stage_length, grid_size and max_steps."
            )
        restore_generator_state(self.np_random, state[GENERATOR_KEY])
        if state["stage_seed"] is not None:
            self._load_stage(int(state["stage_seed"]))
        self._physics = state["physics"]
        self._frames = tuple(frame.copy() for frame in state["frames"])
        self._actions = tuple(state["actions"])
        self._steps = int(state["steps"])

    def render(self) -> np.ndarray | None:
        """The view around the player as an RGB image (``render_mode="rgb_array"``), else None."""
        if self.render_mode != "rgb_array":
            return None
        if self._physics is None:
            return draw_view(generate_stage(0, self.difficulty, self.stage_length), None)
        return draw_view(self.stage, self._physics)
