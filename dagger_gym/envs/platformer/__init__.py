"""The side-scrolling platformer ``DaggerGym/Platformer-v0`` (reference Figure 8, Mario).

The family's files by role (see ``docs/adding-a-task.md``):

- dynamics: :mod:`~dagger_gym.envs.platformer.physics` (integer tile physics) on the stages
  of :mod:`~dagger_gym.envs.platformer.stage` (generated from a seed and a difficulty);
- task: :mod:`~dagger_gym.envs.platformer.env` (reward, termination, the Gymnasium env), with
  the observation's features in :mod:`~dagger_gym.envs.platformer.features`;
- expert: :mod:`~dagger_gym.envs.platformer.planner` (the beam-search planner; named for what
  it is, as benchmarks and tests use the planner on its own);
- render: :mod:`~dagger_gym.envs.platformer.render`;
- the id in :mod:`~dagger_gym.envs.platformer.registration`.
"""

from __future__ import annotations

from dagger_gym.envs.platformer.env import PlatformerEnv
from dagger_gym.envs.platformer.planner import BeamPlanner
from dagger_gym.envs.platformer.stage import TILE_UNITS, Stage, generate_stage

__all__ = ["TILE_UNITS", "BeamPlanner", "PlatformerEnv", "Stage", "generate_stage"]
