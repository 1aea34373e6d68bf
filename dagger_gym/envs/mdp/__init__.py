"""Finite MDPs with known optimal values: ``DaggerGym/RiverSwim-v0``, ``DaggerGym/GridWorld-v0``.

The testbeds of optimistic exploration for system identification (reference §5.1): their
transition and cost tables are public (``transition_matrix``, ``cost_matrix``), so a learner's
regret against the optimal average cost is exact.

The family's files by role (see ``docs/adding-a-task.md``): dynamics and task are the tables,
one module per MDP that builds them (:mod:`~dagger_gym.envs.mdp.riverswim`,
:mod:`~dagger_gym.envs.mdp.gridworld`), stepped by the env they share,
:mod:`~dagger_gym.envs.mdp.tabular`; expert: the average-cost optimal policy, solved by
:mod:`dagger_gym.control.mdp` (the same dynamic programming the learners plan with), so no
expert module here; render: :mod:`~dagger_gym.envs.mdp.render`; the ids in
:mod:`~dagger_gym.envs.mdp.registration`.
"""

from __future__ import annotations

from dagger_gym.envs.mdp.gridworld import GridWorldEnv, gridworld_tables
from dagger_gym.envs.mdp.riverswim import RiverSwimEnv, riverswim_tables
from dagger_gym.envs.mdp.tabular import TabularMDPEnv

__all__ = ["GridWorldEnv", "RiverSwimEnv", "TabularMDPEnv", "gridworld_tables", "riverswim_tables"]
