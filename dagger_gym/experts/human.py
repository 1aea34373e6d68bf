"""A human as the expert: the keyboard (or a gamepad) labels the frame the human is shown.

The reference's kart experiment (Ross, Gordon & Bagnell 2011, §5.1) had a human steer with a
joystick at 5 Hz while DAgger's mixture drove; HG-DAgger (Kelly et al. 2019) lets the human
take over only when the learner goes wrong. :class:`HumanExpert` serves both: at every label it
shows ``env.render()`` (an ``rgb_array`` frame, scaled up) in a pygame window, waits for the
next tick of a fixed rate, reads what the human holds from a key source
(:mod:`dagger_gym.experts.human_input`) and returns the action it means. Holding the takeover
key (space) sets :attr:`HumanExpert.intervening`, which
:class:`~dagger_gym.trainers.HGDAgger` reads to decide who drives and what is aggregated.

Robot-gated trainers (:class:`~dagger_gym.trainers.SafeDAgger`, ``LazyDAgger``,
``ThriftyDAgger``) ask the human only where their gate fires: their envs label on demand
(:class:`~dagger_gym.wrappers.QueryExpert` with ``on_demand=True``), and call
:meth:`HumanExpert.watch` at every frame, so that the window keeps showing the learner
driving (no keys are read then). The trainer sets :attr:`HumanExpert.takeover_reason` when it
hands control to the human, and the window says so ("TAKE OVER: novelty (the learner asked)").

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

_STATUS_LINE = 20
_MIN_WINDOW_WIDTH = 600
_TAKEOVER_PREFIX = "TAKE OVER:"
"""A status line starting so is drawn on a red band (the learner asked the human to drive)."""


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
        frames_watched: How many frames :meth:`watch` showed (a robot-gated trainer's envs show
            every frame; the human labels only those it is asked for).
        takeover_reason: Why a robot-gated trainer asked the human to take over (``"novelty"``,
            ``"risk"``, ``"safety"``, ``"novelty + risk"``); None while the learner drives. The
            trainer sets it, the window shows it.
    """

    privileged = True
    takeover_reason: str | None = None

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
        self.frames_watched = 0
        self.takeover_reason = None
        self.last_action: np.ndarray | None = None
        self._window: _Window | None = None
        self._labelled_since_watch = False
        """Whether a label came after the last watched frame (the human is probably driving)."""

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
            self._labelled_since_watch = True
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

    def watch(self, env: gym.Env[Any, Any]) -> None:
        """Show the env's frame while the learner drives; read no keys, give no label.

        A robot-gated trainer's envs (:class:`~dagger_gym.wrappers.QueryExpert` with
        ``on_demand=True``) call this at every reset and step, so that the human sees the run
        at the same rate as when labelling, and is ready when the learner asks (:meth:`label`).
        Closing the window or pressing Escape sets :attr:`stop_requested`. Without a window
        (``show_window=False``) it does nothing.

        While the human drives (the previous frame was labelled) the frame is shown with the
        label's status and without waiting: the label that follows waits for the tick, so a
        frame the human labels takes one tick, not two. A frame the learner drives waits for
        the tick here; the first frame of a takeover is thus shown for a tick as the robot's,
        then for a tick with "TAKE OVER" before the keys are read.

        Args:
            env: The env (made with ``render_mode="rgb_array"``).
        """
        if not self.show_window:
            return
        window = self._open_window()
        human_drives = self._labelled_since_watch
        self._labelled_since_watch = False
        status = self._status() if human_drives else self._watch_status()
        window.show(self._frame(env), status)
        if window.wait_and_pump(wait=not human_drives):
            self.stop_requested = True
        self.frames_watched += 1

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

    def _status(self) -> tuple[str, ...]:
        label = (
            "-"
            if self.last_action is None
            else np.array2string(np.asarray(self.last_action), precision=2, separator=", ")
        )
        if self.takeover_reason:
            return (
                self.caption,
                f"{_TAKEOVER_PREFIX} {self.takeover_reason} (the learner asked)  |  last label "
                f"{label}  |  Esc quits",
                f"{self.key_map.help}; control returns once the learner would act as you do",
            )
        takeover = "   TAKEOVER" if self.intervening else ""
        return self.caption, f"last label {label}{takeover}  |  {self.key_map.help}; Esc quits"

    def _watch_status(self) -> tuple[str, ...]:
        return (
            self.caption,
            "robot driving - you will be asked to take over when it is unsure",
            f"frames watched {self.frames_watched + 1}, labels given {self.labels_given}"
            "  |  Esc quits",
        )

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
    """The pygame window: one frame scaled up, status lines, a clock at a fixed rate.

    The status area has room for as many lines as the longest status shown so far (two, or
    three for a robot-gated trainer's), so that the window does not change size as it goes.
    """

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
        self.status_lines = 2

    def show(self, frame: np.ndarray, status: tuple[str, ...]) -> None:
        pygame = self._pygame
        height, width = frame.shape[:2]
        scale = self.scale or max(1, -(-_MIN_WINDOW_WIDTH // width))
        self.status_lines = max(self.status_lines, len(status))
        status_height = 4 + _STATUS_LINE * self.status_lines
        size = (width * scale, height * scale + status_height)
        if self.screen is None or self.screen.get_size() != size:
            self.screen = pygame.display.set_mode(size)
            pygame.display.set_caption("dagger-gym: human expert")
        picture = pygame.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1)))
        self.screen.fill((20, 20, 20))
        self.screen.blit(
            pygame.transform.scale(picture, (size[0], size[1] - status_height)), (0, 0)
        )
        for row, line in enumerate(status):
            top = size[1] - status_height + 2 + _STATUS_LINE * row
            if line.startswith(_TAKEOVER_PREFIX):
                pygame.draw.rect(self.screen, (170, 20, 20), (0, top, size[0], _STATUS_LINE))
                text = self.font.render(line, True, (255, 255, 120))
            else:
                text = self.font.render(line, True, (235, 235, 235))
            room = size[0] - 12
            if text.get_width() > room:  # a long line is squeezed to fit rather than cut off
                text = pygame.transform.smoothscale(text, (room, text.get_height()))
            self.screen.blit(text, (6, top + 2))
        pygame.display.flip()

    def wait_and_pump(self, wait: bool = True) -> bool:
        """Wait for the next tick (if ``wait``), handle the window's events; True on quitting."""
        pygame = self._pygame
        if wait and self.rate > 0:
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
