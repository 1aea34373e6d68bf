"""SB3-compatible trainers of the DAgger family (``dagger_gym.trainers``)."""

from dagger_gym.trainers.base import ImitationAlgorithm
from dagger_gym.trainers.bc import BC
from dagger_gym.trainers.dagger import DAgger
from dagger_gym.trainers.schedules import make_beta_schedule

ALGOS: dict[str, type[ImitationAlgorithm]] = {"bc": BC, "dagger": DAgger}
"""Algorithm names (as in ``dagger-gym train --algo NAME``) to trainer classes."""

__all__ = ["ALGOS", "BC", "DAgger", "ImitationAlgorithm", "make_beta_schedule"]
