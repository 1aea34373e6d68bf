"""A planetary rover on overhead maps: IOC with unknown dynamics (reference §5.3, Algorithm 5.4).

The family's files by role (see ``docs/adding-a-task.md``): the maps, physics and cost in
:mod:`~dagger_gym.envs.rover.maps`; the task in :mod:`~dagger_gym.envs.rover.env` (its
expert is value iteration in the true model with the true cost); the frame in
:mod:`~dagger_gym.envs.rover.render`; the id in :mod:`~dagger_gym.envs.rover.registration`.
"""

from dagger_gym.envs.rover.env import SPLITS, Demonstration, RoverEnv
from dagger_gym.envs.rover.maps import (
    OUTCOME_PROBABILITIES,
    TRUE_WEIGHTS,
    RoverMap,
    make_map,
    transition_matrix,
)

__all__ = [
    "OUTCOME_PROBABILITIES",
    "SPLITS",
    "TRUE_WEIGHTS",
    "Demonstration",
    "RoverEnv",
    "RoverMap",
    "make_map",
    "transition_matrix",
]
