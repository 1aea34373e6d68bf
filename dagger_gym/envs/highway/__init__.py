"""Highway driving among traffic, ``DaggerGym/Highway-v0``, on highway-env (an optional extra).

The names below are loaded on first use, so that importing this package (for its
``registration`` module) works without highway-env; using them without it raises an
``ImportError`` that names ``pip install "dagger-gym[highway]"``.

The family's files by role (see ``docs/adding-a-task.md``): no dynamics and no render of its
own, since highway-env simulates the traffic and draws it; task:
:mod:`~dagger_gym.envs.highway.env` (highway-env's reward and episode end, with cloning and
``task_metrics`` added), with the numpy observation of
:mod:`~dagger_gym.envs.highway.observation`; expert: :mod:`~dagger_gym.envs.highway.expert`
(IDM and MOBIL); the id in :mod:`~dagger_gym.envs.highway.registration`.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["ACTIONS", "HighwayEnv", "IDMMobilExpert"]

_MODULES = {"HighwayEnv": "env", "IDMMobilExpert": "expert", "ACTIONS": "expert"}


def __getattr__(name: str) -> Any:
    if name not in _MODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    if _MODULES[name] == "expert":
        # The expert module imports highway-env directly; load the env module first so
        # that a missing extra raises the message with the install command.
        importlib.import_module(f"{__name__}.env")
    return getattr(importlib.import_module(f"{__name__}.{_MODULES[name]}"), name)
