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
  SB3; ``KartVecEnv`` and ``KartVectorEnv`` are importable from this package too, loaded on
  first use), and the id in :mod:`~dagger_gym.envs.kart.registration`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from dagger_gym.envs.kart.env import IMAGE_SIZE, KartEnv
from dagger_gym.envs.kart.track import Track, make_track

if TYPE_CHECKING:
    from dagger_gym.envs.kart.vector import KartVecEnv, KartVectorEnv

__all__ = ["IMAGE_SIZE", "KartEnv", "KartVecEnv", "KartVectorEnv", "Track", "make_track"]

_LAZY = {"KartVecEnv", "KartVectorEnv"}
"""Names of :mod:`~dagger_gym.envs.kart.vector`, imported on first use: it imports SB3 (and so
torch, about 2 s), which making a single kart (``gymnasium.make`` imports this package) does not
need."""


def __getattr__(name: str) -> Any:
    """``KartVecEnv`` and ``KartVectorEnv`` from :mod:`~dagger_gym.envs.kart.vector`, lazily."""
    if name in _LAZY:
        from dagger_gym.envs.kart import vector

        return getattr(vector, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
