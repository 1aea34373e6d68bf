"""SB3-compatible trainers of the DAgger family (``dagger_gym.trainers``)."""

from dagger_gym.trainers.aggrevate import AggreVaTe
from dagger_gym.trainers.base import ImitationAlgorithm
from dagger_gym.trainers.bc import BC
from dagger_gym.trainers.dagger import DAgger
from dagger_gym.trainers.forward import ForwardTraining
from dagger_gym.trainers.hg_dagger import HGDAgger
from dagger_gym.trainers.mixture import MixtureTrainer
from dagger_gym.trainers.schedules import make_beta_schedule
from dagger_gym.trainers.searn import SEARN
from dagger_gym.trainers.serialization import ModelFileError
from dagger_gym.trainers.smile import SMILe

ALGOS: dict[str, type[ImitationAlgorithm]] = {
    "bc": BC,
    "dagger": DAgger,
    "smile": SMILe,
    "searn": SEARN,
    "forward": ForwardTraining,
    "aggrevate": AggreVaTe,
    "hg-dagger": HGDAgger,
}
"""Algorithm names (as in ``dagger-gym train --algo NAME``) to trainer classes."""

__all__ = [
    "ALGOS",
    "BC",
    "SEARN",
    "AggreVaTe",
    "DAgger",
    "ForwardTraining",
    "HGDAgger",
    "ImitationAlgorithm",
    "MixtureTrainer",
    "ModelFileError",
    "SMILe",
    "make_beta_schedule",
]
