"""The RL-competition helicopter: ``DaggerGym/HelicopterHover-v0``, ``-Funnel-v0`` (§4.3).

The family's files by role (see ``docs/adding-a-task.md``):

- dynamics: :mod:`~dagger_gym.envs.helicopter.dynamics` (the simulator, on floats or arrays)
  and :mod:`~dagger_gym.envs.helicopter.model` (observation coordinates, the noise-free map
  and its linearisation, trims);
- task: :mod:`~dagger_gym.envs.helicopter.tasks` (hover and funnel targets, costs, failure
  bounds; plural, as it holds both tasks) and :mod:`~dagger_gym.envs.helicopter.start`
  (episodes started at step t from a given state: the exploration distribution nu_t);
- expert: :mod:`~dagger_gym.envs.helicopter.expert` (LQR / time-varying LQR);
- render: :mod:`~dagger_gym.envs.helicopter.render` (the ``rgb_array`` frame);
- the Gymnasium env :mod:`~dagger_gym.envs.helicopter.env`, the batched
  :mod:`~dagger_gym.envs.helicopter.batch` (N helicopters in one numpy call, for the
  system-identification trainers), and the ids in
  :mod:`~dagger_gym.envs.helicopter.registration`.
"""

from __future__ import annotations

from dagger_gym.envs.helicopter.batch import HelicopterBatch
from dagger_gym.envs.helicopter.env import HelicopterEnv
from dagger_gym.envs.helicopter.tasks import FAILURE_STEP_COST, HelicopterTask, make_task

__all__ = ["FAILURE_STEP_COST", "HelicopterBatch", "HelicopterEnv", "HelicopterTask", "make_task"]
