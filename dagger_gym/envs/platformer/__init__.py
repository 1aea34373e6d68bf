"""The side-scrolling platformer ``DaggerGym/Platformer-v0`` (reference Figure 8, Mario)."""

from __future__ import annotations

from dagger_gym.envs.platformer.env import PlatformerEnv
from dagger_gym.envs.platformer.planner import BeamPlanner
from dagger_gym.envs.platformer.stage import TILE_UNITS, Stage, generate_stage

__all__ = ["TILE_UNITS", "BeamPlanner", "PlatformerEnv", "Stage", "generate_stage"]
