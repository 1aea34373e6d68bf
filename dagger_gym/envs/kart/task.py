"""The kart race, batched over N karts: falls, laps, reward and termination.

:class:`KartRace` holds the state of N karts on one track as arrays and steps them all with one
call; :class:`~dagger_gym.envs.kart.KartEnv` is the race of one kart, and
:mod:`dagger_gym.envs.kart.vector` the race of many. Every operation is elementwise over karts, so
a kart's trajectory does not depend on the batch it is in (the batched env equals N single envs).

Each kart draws its start and its steering noise for the whole episode from its own random
generator when its episode starts, so a step touches no generator and a batch of karts needs no
Python loop (only a kart whose episode ends is reset on its own).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dagger_gym.envs.kart.camera import Camera
from dagger_gym.envs.kart.dynamics import advance, lateral_offset, nearest_sample
from dagger_gym.envs.kart.expert import pure_pursuit
from dagger_gym.envs.kart.track import Track

__all__ = ["MAX_STEPS", "KartRace", "RaceConfig"]

MAX_STEPS = 2000
"""The default horizon (steps); ``DaggerGym/Kart-v0`` registers it as ``max_episode_steps``."""


@dataclass(frozen=True)
class RaceConfig:
    """The race's rules and the kart's constants (see ``KartEnv``'s Arguments)."""

    speed: float = 8.0
    """Metres per second, fixed."""
    period: float = 0.2
    """Seconds per step (5 Hz, as in the reference)."""
    min_turn_radius: float = 6.0
    """Metres, at full lock (steering +-1)."""
    steering_noise: float = 0.0
    """Standard deviation of the noise added to the executed steering."""
    start_offset: float = 0.25
    """Largest lateral offset (metres) of a start."""
    start_heading_noise: float = 0.0
    """Standard deviation (radians) of a start's heading error."""
    respawn_distance: float = 2.0
    """Metres behind the fall point where a fallen kart is put back on the centre line."""
    max_steps: int = MAX_STEPS
    """Steps before an episode is truncated."""
    lookahead: float = 6.0
    """The expert's pure-pursuit lookahead distance along the centre line (metres)."""

    @property
    def step_length(self) -> float:
        """Metres travelled per step."""
        return self.speed * self.period


class KartRace:
    """N karts racing on one track.

    Args:
        track: The track.
        camera: The camera rendering the observations.
        config: The rules.
        n_karts: How many karts.
    """

    def __init__(self, track: Track, camera: Camera, config: RaceConfig, n_karts: int) -> None:
        self.track, self.camera, self.config, self.n_karts = track, camera, config, int(n_karts)
        n = self.n_karts
        self._turn = config.step_length / config.min_turn_radius
        self._respawn_samples = round(config.respawn_distance / track.spacing)
        self._lookahead_samples = max(1, round(config.lookahead / track.spacing))
        self._reward_scale = track.spacing / config.step_length
        self._rows = np.arange(n) * config.max_steps
        self._n_samples = track.n_samples
        self._half_lap = track.n_samples // 2
        self.positions = np.zeros(n, dtype=np.complex128)
        self.headings = np.zeros(n)
        self.indices = np.zeros(n, dtype=np.intp)
        self.progress = np.zeros(n, dtype=np.int64)
        """Centre-line samples travelled since the start (a lap is ``track.n_samples``)."""
        self.falls = np.zeros(n, dtype=np.int64)
        self.steps = np.zeros(n, dtype=np.int64)
        self.noise = np.zeros((n, config.max_steps))
        self.started = np.zeros(n, dtype=bool)

    def start(self, kart: int, rng: np.random.Generator) -> None:
        """Start kart ``kart``'s episode: a random place on the track, its noise drawn."""
        config, track = self.config, self.track
        index = int(rng.integers(track.n_samples))
        offset = rng.uniform(-config.start_offset, config.start_offset)
        heading_error = rng.normal(0.0, config.start_heading_noise)
        self.noise[kart] = rng.normal(0.0, config.steering_noise, config.max_steps)
        self.positions[kart] = track.points[index] + 1j * track.tangents[index] * offset
        self.headings[kart] = track.headings[index] + heading_error
        self.indices[kart] = index
        self.progress[kart] = 0
        self.falls[kart] = 0
        self.steps[kart] = 0
        self.started[kart] = True

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, ...]:
        """Step every kart.

        Args:
            actions: Steering commands, shape (N,); clipped to [-1, 1] before the noise is
                added, and the sum clipped again.

        Returns:
            ``rewards`` (centre-line progress in units of a step's length: 1 per step at full
            speed along the road; a fall's respawn subtracts the distance lost), ``fell``,
            ``terminated`` (a lap completed) and ``truncated`` (the step limit), all shape (N,).
        """
        track, n_samples = self.track, self._n_samples
        noise = self.noise.take(self._rows + self.steps)
        # minimum/maximum rather than np.clip, whose Python wrapper costs microseconds a call.
        commands = np.minimum(np.maximum(actions, -1.0), 1.0)
        steering = np.minimum(np.maximum(commands + noise, -1.0), 1.0)
        self.positions, self.headings = advance(
            self.positions, self.headings, steering, self.config.step_length, self._turn
        )
        indices = nearest_sample(track, self.positions, self.indices)
        half = self._half_lap
        moved = (indices - self.indices + half) % n_samples - half
        fell = np.abs(lateral_offset(track, self.positions, indices)) > track.half_width
        if fell.any():
            indices, moved = self._respawn(fell, indices, moved)
        self.indices = indices
        self.progress += moved
        self.steps += 1
        terminated = self.progress >= n_samples
        truncated = (self.steps >= self.config.max_steps) & ~terminated
        return moved * self._reward_scale, fell, terminated, truncated

    def _respawn(
        self, fell: np.ndarray, indices: np.ndarray, moved: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Put fallen karts back on the centre line, ``respawn_distance`` behind the fall."""
        track = self.track
        back = np.where(fell, self._respawn_samples, 0)
        indices = (indices - back) % track.n_samples
        self.positions = np.where(fell, track.points[indices], self.positions)
        self.headings = np.where(fell, track.headings[indices], self.headings)
        self.falls += fell
        return indices, moved - back

    def observe(self) -> np.ndarray:
        """Every kart's egocentric image, uint8, shape (N, H, W, C)."""
        return self.camera.images(self.positions, self.headings)

    def expert_actions(self) -> np.ndarray:
        """The expert's steering commands, shape (N,), from the true poses.

        :func:`~dagger_gym.envs.kart.expert.pure_pursuit` toward the centre-line point
        ``lookahead`` metres ahead of each kart's nearest sample.
        """
        return pure_pursuit(
            self.track,
            self.positions,
            self.headings,
            self.indices,
            self._lookahead_samples,
            self.config.min_turn_radius,
        )

    def lap_fraction(self, kart: int) -> float:
        """How much of a lap kart ``kart`` has covered (negative if it went backwards)."""
        return float(self.progress[kart]) / self._n_samples

    def task_metrics(self, kart: int) -> dict[str, float]:
        """``falls_per_lap`` of kart ``kart``'s episode, weighted by the laps it covered.

        A lap completed weighs 1; an episode truncated part-way weighs the fraction covered (at
        least 0.001), so the weighted mean over episodes is total falls over total laps.
        """
        weight = min(max(self.lap_fraction(kart), 1e-3), 1.0)
        return {"falls_per_lap": float(self.falls[kart]) / weight, "weight": weight}

    _STATE_KEYS = ("position", "heading", "index", "progress", "falls", "steps", "noise", "started")

    def get_kart(self, kart: int) -> dict[str, Any]:
        """A copy of kart ``kart``'s state (its random generator is not included)."""
        return {
            "position": complex(self.positions[kart]),
            "heading": float(self.headings[kart]),
            "index": int(self.indices[kart]),
            "progress": int(self.progress[kart]),
            "falls": int(self.falls[kart]),
            "steps": int(self.steps[kart]),
            "noise": self.noise[kart].copy(),
            "started": bool(self.started[kart]),
        }

    def set_kart(self, kart: int, state: dict[str, Any]) -> None:
        """Restore kart ``kart`` from :meth:`get_kart`.

        Raises:
            ValueError: If the state is not one of this race's (other keys, track or limits).
        """
        if not isinstance(state, dict) or set(state) != set(self._STATE_KEYS):
            raise ValueError("set_state() takes a dict returned by get_state() of a Kart env.")
        noise = np.asarray(state["noise"], dtype=np.float64)
        if noise.shape != (self.config.max_steps,) or not (
            0 <= state["index"] < self.track.n_samples and 0 <= state["steps"] <= noise.size
        ):
            raise ValueError(
                "This state does not fit this env: restore states only into a Kart env built "
                "with the same track and max_steps as the one that produced them."
            )
        self.positions[kart] = state["position"]
        self.headings[kart] = state["heading"]
        self.indices[kart] = state["index"]
        self.progress[kart] = state["progress"]
        self.falls[kart] = state["falls"]
        self.steps[kart] = state["steps"]
        self.noise[kart] = noise
        self.started[kart] = state["started"]

    def require_started(self, karts: Sequence[int] | None = None) -> None:
        """Raise if a kart's episode has not started (``reset()`` was not called).

        Raises:
            RuntimeError: Naming the fix.
        """
        started = self.started if karts is None else self.started[list(karts)]
        if not started.all():
            raise RuntimeError("The kart race has not started: call reset() first.")
