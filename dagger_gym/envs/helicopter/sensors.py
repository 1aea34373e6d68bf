"""What the helicopter's sensors return of its state: the whole body, or position and attitude.

The observation is a selection of the Markov state in observation coordinates (the body's 12
entries, then the pending controls) with optional Gaussian noise on the body's entries (the
pending controls are the controller's own and exact). With every entry and no noise it is a
plain slice, so the default helicopter's step costs what it did before sensors existed.
"""

from __future__ import annotations

import math

import numpy as np

from dagger_gym.naming import did_you_mean

__all__ = ["OBSERVATIONS", "Sensors", "check_noise_scale"]

OBSERVATIONS = ("full", "position_attitude")
"""What ``HelicopterEnv(observation=...)`` observes: the whole body state, or position and
attitude only (a GPS and an attitude estimator: no velocities, no rates)."""
_POSITION_ATTITUDE = (3, 4, 5, 9, 10, 11)
_BODY = 12


def check_noise_scale(noise_scale: object, name: str = "noise_scale") -> float:
    """``noise_scale`` as a float, or a ValueError naming it (as ``name``)."""
    if isinstance(noise_scale, bool) or not isinstance(noise_scale, (int, float, np.number)):
        raise ValueError(f"{name} must be a number >= 0, got {noise_scale!r}.")
    if not (math.isfinite(noise_scale) and noise_scale >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {noise_scale!r}.")
    return float(noise_scale)


class Sensors:
    """The observed entries of a state of ``observed`` entries, and their noise.

    Args:
        observation: ``"full"`` or ``"position_attitude"``.
        sensor_noise: The noise's standard deviation on each observed body entry.
        observed: The state's length in observation coordinates (12, plus the pending
            controls if they are observed).

    Raises:
        ValueError: For an unknown observation or a negative noise.
    """

    def __init__(self, observation: str, sensor_noise: float, observed: int) -> None:
        if observation not in OBSERVATIONS:
            raise ValueError(
                f"observation must be one of {OBSERVATIONS}, got {observation!r}"
                f"{did_you_mean(str(observation), OBSERVATIONS)}"
            )
        self.observation = observation
        self.noise = check_noise_scale(sensor_noise, "sensor_noise")
        body = range(_BODY) if observation == "full" else _POSITION_ATTITUDE
        selected = np.array([*body, *range(_BODY, observed)], dtype=np.int64)
        self.size = len(selected)
        self.index: slice | np.ndarray = slice(0, observed) if self.full else selected
        self._noisy = np.arange(self.size) < len(body)

    @property
    def full(self) -> bool:
        """Whether every body entry is observed (then a linear model of them is exact)."""
        return self.observation == "full"

    def read(self, state: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The observation of ``state`` (a new array), noise drawn from ``rng`` if any."""
        sensed = np.array(state[self.index])
        if self.noise:
            sensed += np.where(self._noisy, rng.standard_normal(self.size) * self.noise, 0.0)
        return sensed
