"""What a human presses, and the action it means: key sources and key maps for the human expert.

A *key source* says which keys (and gamepad axes) are held at the moment it is polled:
:class:`PygameKeySource` reads the keyboard and the first gamepad of a pygame window,
:class:`ScriptedKeySource` replays a list of steps, so that the human expert runs headless in
tests (``SDL_VIDEODRIVER=dummy``) and in scripted demonstrations. A *key map* turns what is held
into one action of the env's action space (:meth:`KeyMap.for_space` builds the default one).

Keys are named as ``pygame.key.name`` names them: ``"left"``, ``"right"``, ``"up"``, ``"down"``,
``"space"``, ``"z"``, ``"x"``, ``"1"``, ...
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from dagger_gym.naming import did_you_mean

__all__ = [
    "GAMEPAD_BUTTONS",
    "HumanInput",
    "KeyMap",
    "KeySource",
    "PygameKeySource",
    "ScriptedKeySource",
]

GAMEPAD_BUTTONS: dict[int, str] = {0: "z", 1: "x", 4: "space", 5: "space"}
"""Gamepad buttons as keys: A jumps (``z``), B runs (``x``), either shoulder takes over."""

_STICK_DEAD_ZONE = 0.5
"""How far the stick must lean before it counts as an arrow key (analog use has its own)."""


@dataclass(frozen=True)
class HumanInput:
    """What the human holds at one poll.

    Attributes:
        keys: Names of the keys held (gamepad buttons and the stick arrive as keys too).
        axes: The first gamepad's axes in [-1, 1] (empty without a gamepad); a ``Box`` key
            map steers proportionally with axis 0, as the reference's human did with a joystick.
    """

    keys: frozenset[str] = frozenset()
    axes: tuple[float, ...] = ()


class KeySource(Protocol):
    """Anything that says, when polled, what the human holds now."""

    def poll(self) -> HumanInput:
        """The keys and axes held at this moment."""
        ...


class ScriptedKeySource:
    """Replays a fixed list of steps: the keys held at the 1st, 2nd, ... poll.

    After the script ends, nothing is held. A script file has one line per poll, the names of
    the keys held separated by spaces (``-`` for none); a line ``N: keys`` stands for N polls
    holding the same keys; ``#`` starts a comment; blank lines are skipped.
    Example (20 polls steering right, then 5 taking over while steering left)::

        20: right
        5: space left

    Args:
        steps: The keys held at each poll (each an iterable of key names).
    """

    def __init__(self, steps: Iterable[Iterable[str]]) -> None:
        self.steps: list[frozenset[str]] = [frozenset(step) for step in steps]
        self.polls = 0
        """How many times :meth:`poll` has been called."""

    def poll(self) -> HumanInput:
        """The next step of the script (nothing held once it has ended)."""
        keys = self.steps[self.polls] if self.polls < len(self.steps) else frozenset()
        self.polls += 1
        return HumanInput(keys)

    @property
    def keys(self) -> frozenset[str]:
        """Every key the script presses."""
        return frozenset().union(*self.steps)

    @classmethod
    def parse(cls, text: str, source: str = "the key script") -> ScriptedKeySource:
        """Read a script in the format above.

        Raises:
            ValueError: For a repeat count that is not a whole number >= 1, naming the line.
        """
        steps: list[frozenset[str]] = []
        for number, raw in enumerate(text.splitlines(), start=1):
            line = raw.split("#", 1)[0].strip()
            count = 1
            if ":" in line:
                head, line = (part.strip() for part in line.split(":", 1))
                if not head.isdigit() or int(head) < 1:
                    raise ValueError(
                        f"Line {number} of {source} starts with {head!r}: a line is "
                        "'N: keys' with N a whole number >= 1, or just the keys of one step."
                    )
                count = int(head)
            elif not line:
                continue  # blank and comment lines are spacing; '-' holds nothing for a step
            keys = frozenset(word for word in line.replace(",", " ").split() if word != "-")
            steps.extend([keys] * count)
        return cls(steps)

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> ScriptedKeySource:
        """Read a script file (see the class docstring for the format)."""
        with open(path, encoding="utf-8") as handle:
            return cls.parse(handle.read(), source=str(path))


class PygameKeySource:
    """The keyboard and the first gamepad of the pygame window the human expert opened.

    Args:
        keys: The key names to read (the key map's and the takeover key).
        gamepad_buttons: Gamepad button numbers to key names (default :data:`GAMEPAD_BUTTONS`).
    """

    def __init__(
        self, keys: Iterable[str], gamepad_buttons: Mapping[int, str] | None = None
    ) -> None:
        import pygame

        self._pygame = pygame
        self.key_codes = {name: pygame.key.key_code(name) for name in sorted(set(keys))}
        self.gamepad_buttons = dict(GAMEPAD_BUTTONS if gamepad_buttons is None else gamepad_buttons)
        self._gamepad: Any = None

    def poll(self) -> HumanInput:
        """The keys held now (the window pumps pygame's event queue before each poll)."""
        pygame = self._pygame
        pressed = pygame.key.get_pressed()
        keys = {name for name, code in self.key_codes.items() if pressed[code]}
        gamepad = self._first_gamepad()
        if gamepad is None:
            return HumanInput(frozenset(keys))
        axes = tuple(float(gamepad.get_axis(i)) for i in range(gamepad.get_numaxes()))
        keys |= _stick_as_arrows(axes, gamepad.get_hat(0) if gamepad.get_numhats() else (0, 0))
        for button, name in self.gamepad_buttons.items():
            if button < gamepad.get_numbuttons() and gamepad.get_button(button):
                keys.add(name)
        return HumanInput(frozenset(keys), axes)

    def _first_gamepad(self) -> Any:
        joystick = self._pygame.joystick
        if not joystick.get_init():
            joystick.init()
        if self._gamepad is None and joystick.get_count() > 0:
            self._gamepad = joystick.Joystick(0)
        return self._gamepad


def _stick_as_arrows(axes: Sequence[float], hat: tuple[int, int]) -> set[str]:
    x = (axes[0] if axes else 0.0) + hat[0]
    y = (axes[1] if len(axes) > 1 else 0.0) - hat[1]  # pygame's hat points up, the stick down
    arrows = set()
    if x < -_STICK_DEAD_ZONE:
        arrows.add("left")
    if x > _STICK_DEAD_ZONE:
        arrows.add("right")
    if y < -_STICK_DEAD_ZONE:
        arrows.add("up")
    if y > _STICK_DEAD_ZONE:
        arrows.add("down")
    return arrows


@dataclass
class KeyMap:
    """Turns what the human holds into one action of ``action_space``.

    Build the default one with :meth:`for_space`. ``Box`` actions: ``axis_keys`` give, per
    action dimension, the keys that push it to its low and high bound (nothing held: the
    centre, 0 where the bounds allow); a gamepad's axis 0 steers dimension 0 proportionally.
    Discrete actions: the first listed key held in ``bindings`` wins, else ``default``.
    ``MultiBinary``: ``bindings`` maps each key to the button (index) it presses.

    Attributes:
        action_space: The env's action space.
        bindings: Key name to action (Discrete) or to button index (MultiBinary).
        axis_keys: Per ``Box`` dimension, the (low key, high key) pair.
        default: The Discrete action when no bound key is held.
        help: A line telling the human the keys, shown under the picture.
    """

    action_space: gym.Space[Any]
    bindings: dict[str, int] = field(default_factory=dict)
    axis_keys: list[tuple[str, str]] = field(default_factory=list)
    default: int = 0
    help: str = ""

    @property
    def keys(self) -> frozenset[str]:
        """Every key this map reads."""
        return frozenset(self.bindings) | frozenset(k for pair in self.axis_keys for k in pair)

    def __call__(self, held: HumanInput) -> np.ndarray:
        """The action ``held`` means, in the action space's dtype."""
        space = self.action_space
        if isinstance(space, gym.spaces.Box):
            return self._box_action(held)
        if isinstance(space, gym.spaces.MultiBinary):
            buttons = np.zeros(space.shape, dtype=space.dtype)
            for key in held.keys & frozenset(self.bindings):
                buttons.flat[self.bindings[key]] = 1
            return buttons
        for key, action in self.bindings.items():
            if key in held.keys:
                return np.asarray(action, dtype=space.dtype)
        return np.asarray(self.default, dtype=space.dtype)

    def _box_action(self, held: HumanInput) -> np.ndarray:
        space = self.action_space
        assert isinstance(space, gym.spaces.Box)
        low, high = space.low.reshape(-1), space.high.reshape(-1)
        action = np.clip(np.zeros_like(low), low, high)  # "nothing held" is the centre
        for dim, (low_key, high_key) in enumerate(self.axis_keys):
            push = float(high_key in held.keys) - float(low_key in held.keys)
            if dim == 0 and held.axes and abs(held.axes[0]) > 0.1:
                push = held.axes[0]  # a gamepad's stick steers proportionally
            if push:
                bound = high[dim] if push > 0 else low[dim]
                action[dim] = action[dim] + abs(push) * (bound - action[dim])
        return action.reshape(space.shape).astype(space.dtype)

    @classmethod
    def for_space(cls, action_space: gym.Space[Any]) -> KeyMap:
        """The default keys of an action space.

        - ``Box`` (a kart's steering Box(1,) in [-1, 1], Pendulum's torque): left/right
          arrows push dimension 0 to its low/high bound, down/up dimension 1; nothing held: 0.
        - ``Discrete(2)``: left 0, right 1 (CartPole); ``Discrete(3)``: left 0, nothing 1,
          right 2 (MountainCar, Acrobot); any ``Discrete(n)``: number keys 0-9 choose the
          action (nothing held: 0, or the middle action for n = 3).
        - ``MultiBinary(4)`` (a platformer's left, right, jump, speed): left, right, up or z,
          x or left shift; other ``MultiBinary(n)``: number keys 1..n press buttons 0..n-1.

        Raises:
            TypeError: For spaces without default keys (give ``HumanExpert`` a ``key_map``).
        """
        if isinstance(action_space, gym.spaces.Box) and action_space.shape:
            pairs = [("left", "right"), ("down", "up")][: int(np.prod(action_space.shape))]
            names = ["left/right arrows", "down/up arrows"][: len(pairs)]
            return cls(action_space, axis_keys=pairs, help=f"steer: {', '.join(names)}")
        if isinstance(action_space, gym.spaces.Discrete):
            return _discrete_map(action_space)
        if isinstance(action_space, gym.spaces.MultiBinary) and len(action_space.shape) == 1:
            n = int(action_space.shape[0])
            if n == 4:
                bindings = {"left": 0, "right": 1, "up": 2, "z": 2, "x": 3, "left shift": 3}
                return cls(action_space, bindings, help="left/right arrows, jump: up or z, run: x")
            bindings = {str(i + 1): i for i in range(min(n, 9))}
            return cls(action_space, bindings, help=f"buttons: keys 1-{min(n, 9)}")
        raise TypeError(
            f"No default keys for the action space {action_space}: give HumanExpert a "
            "key_map=KeyMap(action_space, bindings={'key name': action, ...})."
        )

    def check_keys(self, keys: Iterable[str], also: Iterable[str] = ()) -> None:
        """Refuse key names this map (or ``also``: the takeover key) never reads.

        Raises:
            ValueError: For an unknown key, naming the closest one.
        """
        known = self.keys | frozenset(also)
        for key in sorted(set(keys) - known):
            hint = did_you_mean(key, known)
            raise ValueError(
                f"The key {key!r} does nothing for {self.action_space}.{hint} Keys read: "
                f"{sorted(known)}."
            )


def _discrete_map(space: gym.spaces.Discrete) -> KeyMap:
    n, start = int(space.n), int(space.start)
    bindings = {str(i): start + i for i in range(min(n, 10))}
    if n == 2:
        bindings = {"left": start, "right": start + 1, **bindings}
        return KeyMap(space, bindings, default=start, help="left/right arrows (nothing: left)")
    if n == 3:
        bindings = {"left": start, "right": start + 2, **bindings}
        return KeyMap(space, bindings, default=start + 1, help="left/right arrows")
    return KeyMap(space, bindings, default=start, help=f"actions: number keys 0-{min(n, 10) - 1}")
