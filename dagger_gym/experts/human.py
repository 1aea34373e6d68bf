"""A human as the expert: the keyboard (or a gamepad) labels the frame the human is shown.

The reference's kart experiment (Ross, Gordon & Bagnell 2011, §5.1) had a human steer with a
joystick at 5 Hz while DAgger's mixture drove; HG-DAgger (Kelly et al. 2019) lets the human
take over only when the learner goes wrong. :class:`HumanExpert` serves both: at every label it
shows ``env.render()`` (an ``rgb_array`` frame, scaled up) in a pygame window, waits for the
next tick of a fixed rate, reads what the human holds from a key source
(:mod:`dagger_gym.experts.human_input`) and returns the action it means. Holding the takeover
key (space) sets :attr:`HumanExpert.intervening`, which
:class:`~dagger_gym.trainers.HGDAgger` reads to decide who drives and what is aggregated.

It is a privileged expert in the sense of :class:`~dagger_gym.experts.Expert`: it needs the env
itself (to render it), so it labels only inside the env's process, one env at a time.
"""

from __future__ import annotations

import os
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

from dagger_gym.experts.base import Expert, ExpertError
from dagger_gym.experts.checks import WhereLabel
from dagger_gym.experts.human_input import KeyMap, KeySource, PygameKeySource, ScriptedKeySource

__all__ = ["HumanExpert", "InterveningExpert"]

_STATUS_HEIGHT = 44
_MIN_WINDOW_WIDTH = 600


@runtime_checkable
class InterveningExpert(Protocol):
    """An expert that says, for the state it labelled last, whether it takes over."""

    intervening: bool
    """True while the expert holds control (HG-DAgger's gate, g(s) = 1 in Kelly et al.)."""


class HumanExpert(Expert):
    """The human's keys (or gamepad) as the expert's label, in a pygame window at a fixed rate.

    Each :meth:`label` draws the env's current frame, waits until ``1 / rate`` seconds have
    passed since the previous label (so that the env runs at ``rate`` Hz, the reference's 5 Hz),
    polls the key source and maps what is held to an action with the key map. Closing the
    window or pressing Escape sets :attr:`stop_requested` (the ``play`` command then stops after
    saving what was collected); labels keep coming (nothing held) so that the env can finish
    its step.

    The env must be made with ``render_mode="rgb_array"``.

    Args:
        action_space: The env's action space.
        key_source: Where the keys come from: the pygame window's keyboard and first gamepad
            (default), or a :class:`~dagger_gym.experts.human_input.ScriptedKeySource` for
            headless runs (with ``SDL_VIDEODRIVER=dummy``).
        key_map: What the keys mean (default :meth:`KeyMap.for_space`).
        rate: Labels per second (Hz); 0 labels as fast as the env runs (scripted runs).
        takeover_key: The key that sets :attr:`intervening` while held (HG-DAgger's gate).
        scale: Integer scale factor of the frame (default: the smallest that makes the window
            at least 600 pixels wide).
        caption: A line shown under the picture (``play`` says what the human is doing).
        show_window: Open a window (False: only read the key source; no rendering).

    Attributes:
        intervening: Whether the takeover key was held at the last label.
        stop_requested: Whether the human closed the window or pressed Escape.
        labels_given: How many labels the human has given.
    """

    privileged = True

    def __init__(
        self,
        action_space: gym.Space[Any],
        key_source: KeySource | None = None,
        key_map: KeyMap | None = None,
        rate: float = 5.0,
        takeover_key: str = "space",
        scale: int | None = None,
        caption: str = "",
        show_window: bool = True,
    ) -> None:
        super().__init__(action_space)
        if isinstance(rate, bool) or not isinstance(rate, int | float) or rate < 0:
            raise ValueError(f"rate must be labels per second >= 0 (0: no waiting), got {rate!r}.")
        if scale is not None and (not isinstance(scale, int) or scale < 1):
            raise ValueError(f"scale must be a whole number >= 1 (or None), got {scale!r}.")
        self.key_map = KeyMap.for_space(action_space) if key_map is None else key_map
        self.takeover_key = takeover_key
        if isinstance(key_source, ScriptedKeySource):
            self.key_map.check_keys(key_source.keys, also=(takeover_key, "escape"))
        self.key_source = key_source
        self.rate = float(rate)
        self.scale = scale
        self.caption = caption
        self.show_window = show_window
        self.intervening = False
        self.stop_requested = False
        self.labels_given = 0
        self.last_action: np.ndarray | None = None
        self._window: _Window | None = None

    def __repr__(self) -> str:
        source = type(self.key_source).__name__ if self.key_source else "PygameKeySource"
        return f"HumanExpert(action_space={self.action_space}, key_source={source})"

    def __getstate__(self) -> dict[str, Any]:
        # A copy (an env cloned for evaluation) shares no window with the original.
        state = dict(self.__dict__)
        state["_window"] = None
        return state

    def _label(self, observation: Any, env: gym.Env[Any, Any] | None) -> Any:
        if env is None:
            raise ExpertError(
                "HumanExpert shows the human the env's frame, so it labels only with the env at "
                "hand: wrap the env with dagger_gym.wrappers.QueryExpert(env, human_expert)."
            )
        if self.show_window:
            window = self._open_window()
            window.show(self._frame(env), self._status())
            if window.wait_and_pump():
                self.stop_requested = True
        elif self.key_source is None:
            raise ExpertError("HumanExpert(show_window=False) needs a key_source to read.")
        source = self.key_source
        assert source is not None  # the window made the keyboard source
        held = source.poll()
        if "escape" in held.keys:
            self.stop_requested = True
        self.intervening = self.takeover_key in held.keys
        action = self.key_map(held)
        self.last_action = action
        self.labels_given += 1
        return action

    def label_batch(self, observations: Any, where: WhereLabel | None = None) -> np.ndarray:
        """A human labels the one frame shown, never a batch of bare observations.

        Raises:
            ExpertError: Always, with the way to use the human expert.
        """
        raise ExpertError(
            "HumanExpert labels the frame it shows the human, one env at a time: the trainer "
            "labels through QueryExpert (train with n_envs=1, as `dagger-gym play` does)."
        )

    def _frame(self, env: gym.Env[Any, Any]) -> np.ndarray:
        if env.render_mode != "rgb_array":
            spec = env.spec.id if env.spec is not None else type(env.unwrapped).__name__
            raise ExpertError(
                f"HumanExpert shows env.render() frames, but {spec} was made with render_mode="
                f"{env.render_mode!r}: make it with gym.make(..., render_mode='rgb_array')."
            )
        frame = np.asarray(env.render())
        if frame.ndim != 3 or frame.shape[2] not in (3, 4):
            raise ExpertError(
                f"env.render() returned an array of shape {frame.shape}; HumanExpert shows "
                "(height, width, 3) rgb frames."
            )
        return frame[:, :, :3].astype(np.uint8, copy=False)

    def _status(self) -> tuple[str, str]:
        label = (
            "-"
            if self.last_action is None
            else np.array2string(np.asarray(self.last_action), precision=2, separator=", ")
        )
        takeover = "   TAKEOVER" if self.intervening else ""
        return self.caption, f"last label {label}{takeover}  |  {self.key_map.help}; Esc quits"

    def _open_window(self) -> _Window:
        if self._window is None:
            self._window = _Window(self.rate, self.scale)
            if self.key_source is None:
                keys = self.key_map.keys | {self.takeover_key}
                self.key_source = PygameKeySource(keys)
        return self._window

    def screenshot(self, path: str | os.PathLike[str]) -> None:
        """Save what the window shows now (its whole surface) as an image file (PNG by name).

        Raises:
            RuntimeError: If no window is open yet.
        """
        if self._window is None:
            raise RuntimeError("HumanExpert has no window yet: it opens at the first label.")
        self._window.save(path)

    def close(self) -> None:
        """Close the window (a later label opens a new one)."""
        if self._window is not None:
            self._window.close()
            self._window = None


class _Window:
    """The pygame window: one frame scaled up, two status lines, a clock at a fixed rate."""

    def __init__(self, rate: float, scale: int | None) -> None:
        import pygame

        self._pygame = pygame
        pygame.display.init()
        pygame.font.init()
        self.rate = rate
        self.scale = scale
        self.clock = pygame.time.Clock()
        self.font = pygame.font.Font(None, 20)
        self.screen: Any = None

    def show(self, frame: np.ndarray, status: tuple[str, str]) -> None:
        pygame = self._pygame
        height, width = frame.shape[:2]
        scale = self.scale or max(1, -(-_MIN_WINDOW_WIDTH // width))
        size = (width * scale, height * scale + _STATUS_HEIGHT)
        if self.screen is None or self.screen.get_size() != size:
            self.screen = pygame.display.set_mode(size)
            pygame.display.set_caption("dagger-gym: human expert")
        picture = pygame.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1)))
        self.screen.fill((20, 20, 20))
        self.screen.blit(
            pygame.transform.scale(picture, (size[0], size[1] - _STATUS_HEIGHT)), (0, 0)
        )
        for row, line in enumerate(status):
            text = self.font.render(line, True, (235, 235, 235))
            self.screen.blit(text, (6, size[1] - _STATUS_HEIGHT + 4 + 20 * row))
        pygame.display.flip()

    def wait_and_pump(self) -> bool:
        """Wait for the next tick, handle the window's events; True if the human quit."""
        pygame = self._pygame
        if self.rate > 0:
            self.clock.tick(self.rate)
        quit_requested = False
        for event in pygame.event.get():
            if event.type == pygame.QUIT or (
                event.type == pygame.KEYDOWN and event.key == pygame.K_ESCAPE
            ):
                quit_requested = True
        return quit_requested

    def save(self, path: str | os.PathLike[str]) -> None:
        self._pygame.image.save(self.screen, os.fspath(path))

    def close(self) -> None:
        self._pygame.display.quit()
