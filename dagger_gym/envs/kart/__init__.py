"""Kart racing from a small egocentric image: ``DaggerGym/Kart-v0`` (reference Figure 7).

The family's files by role (see ``docs/adding-a-task.md``):

- dynamics: :mod:`~dagger_gym.envs.kart.dynamics` (kinematics, batched) on the track of
  :mod:`~dagger_gym.envs.kart.track` (generated from a seed);
- task: :mod:`~dagger_gym.envs.kart.task` (falls, laps, reward, termination, batched);
- expert: :mod:`~dagger_gym.envs.kart.expert` (pure pursuit from the true pose);
- render: :mod:`~dagger_gym.envs.kart.render`, and the observation's
  :mod:`~dagger_gym.envs.kart.camera`;
- the Gymnasium env :mod:`~dagger_gym.envs.kart.env`, its action space
  :mod:`~dagger_gym.envs.kart.steering` (continuous or ``discrete_steering``), the batched
  version :mod:`~dagger_gym.envs.kart.vector` (N karts in one numpy call, for Gymnasium and
  SB3), and the id in :mod:`~dagger_gym.envs.kart.registration`.
"""

from __future__ import annotations

from dagger_gym.envs.kart.env import IMAGE_SIZE, KartEnv
from dagger_gym.envs.kart.track import Track, make_track

__all__ = ["IMAGE_SIZE", "KartEnv", "Track", "make_track"]
