"""Kart racing from a small egocentric image: ``DaggerGym/Kart-v0`` (reference Figure 7).

Modules: :mod:`~dagger_gym.envs.kart.track` (the track from a seed),
:mod:`~dagger_gym.envs.kart.dynamics` (kinematics, batched), :mod:`~dagger_gym.envs.kart.camera`
(the observation), :mod:`~dagger_gym.envs.kart.task` (falls, laps, reward and the expert, batched),
:mod:`~dagger_gym.envs.kart.env` (the Gymnasium env), :mod:`~dagger_gym.envs.kart.render`,
:mod:`~dagger_gym.envs.kart.vector` (N karts in one numpy call, for Gymnasium and SB3).
"""

from __future__ import annotations

from dagger_gym.envs.kart.env import IMAGE_SIZE, KartEnv
from dagger_gym.envs.kart.track import Track, make_track

__all__ = ["IMAGE_SIZE", "KartEnv", "Track", "make_track"]
