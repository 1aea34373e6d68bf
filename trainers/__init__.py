"""SB3-compatible trainers of the DAgger family (``dagger_gym.trainers``)."""

from dagger_gym.trainers.algorithms.aggrevate import AggreVaTe
from dagger_gym.trainers.algorithms.bc import BC
from dagger_gym.trainers.algorithms.dagger import DAgger
from dagger_gym.trainers.algorithms.forward import ForwardTraining
from dagger_gym.trainers.algorithms.hg_dagger import HGDAgger
from dagger_gym.trainers.algorithms.mixture import MixtureTrainer
from dagger_gym.trainers.algorithms.schedules import make_beta_schedule
from dagger_gym.trainers.algorithms.searn import SEARN
from dagger_gym.trainers.algorithms.smile import SMILe
from dagger_gym.trainers.files.serialization import ModelFileError
from dagger_gym.trainers.gated import (
    EnsembleDAgger,
    GatedDAgger,
    LazyDAgger,
    SafeDAgger,
    ThriftyDAgger,
)
from dagger_gym.trainers.imitation.base import ImitationAlgorithm
from dagger_gym.trainers.ioc import BatchIOC, DAggerIOC, OracleIOC
from dagger_gym.trainers.loop.rounds import RoundAlgorithm
from dagger_gym.trainers.structured import StructuredDAgger
from dagger_gym.trainers.sysid import (
    AbbeelSysID,
    BatchSubspaceID,
    BatchSysID,
    DAggerModelCompression,
    DAggerSubspaceID,
    DAggerSysID,
    SysIDAlgorithm,
)
from dagger_gym.trainers.sysid.optimistic import OptimisticSysID

ALGOS: dict[str, type[RoundAlgorithm]] = {
    "bc": BC,
    "dagger": DAgger,
    "smile": SMILe,
    "searn": SEARN,
    "forward": ForwardTraining,
    "aggrevate": AggreVaTe,
    "hg-dagger": HGDAgger,
    "safe-dagger": SafeDAgger,
    "ensemble-dagger": EnsembleDAgger,
    "lazy-dagger": LazyDAgger,
    "thrifty-dagger": ThriftyDAgger,
    "dagger-sysid": DAggerSysID,
    "batch-sysid": BatchSysID,
    "abbeel-sysid": AbbeelSysID,
    "optimistic-sysid": OptimisticSysID,
    "dagger-subspace": DAggerSubspaceID,
    "batch-subspace": BatchSubspaceID,
    "dagger-compression": DAggerModelCompression,
    "dagger-ioc": DAggerIOC,
    "batch-ioc": BatchIOC,
    "oracle-ioc": OracleIOC,
}
"""Algorithm names (as in ``dagger-gym train --algo NAME``) to trainer classes, every one on
the one round loop (:class:`~dagger_gym.trainers.loop.rounds.RoundAlgorithm`). The
system-identification trainers (reference §4.3) learn a dynamics model and solve a controller
in it (``dagger-subspace`` and ``batch-subspace``, §5.2, from histories when the observation
is not the state; ``dagger-compression``, §5.4, a time-varying linear model of a known
simulator fitted where its controllers fly); ``optimistic-sysid`` (§5.1-5.2) learns a
finite MDP by optimistic exploration; ``dagger-ioc``, ``batch-ioc`` and ``oracle-ioc`` (§5.3,
Algorithm 5.4) learn a cost by inverse optimal control while the dynamics are learned.
``safe-dagger``, ``ensemble-dagger``, ``lazy-dagger`` and ``thrifty-dagger`` are the robot-gated
variants of DAgger: the learner asks the expert only where its gate fires.
:class:`StructuredDAgger` (Algorithm 4.2, inference machines on graphs) runs the same loop on
graphs rather than an env, so it has no name here: the command line trains on envs
(``DaggerGym/PointCloud-v0`` is the same task as an env, for the imitation trainers)."""

__all__ = [
    "ALGOS",
    "BC",
    "SEARN",
    "AbbeelSysID",
    "AggreVaTe",
    "BatchIOC",
    "BatchSubspaceID",
    "BatchSysID",
    "DAgger",
    "DAggerIOC",
    "DAggerModelCompression",
    "DAggerSubspaceID",
    "DAggerSysID",
    "EnsembleDAgger",
    "ForwardTraining",
    "GatedDAgger",
    "HGDAgger",
    "ImitationAlgorithm",
    "LazyDAgger",
    "MixtureTrainer",
    "ModelFileError",
    "OptimisticSysID",
    "OracleIOC",
    "RoundAlgorithm",
    "SMILe",
    "SafeDAgger",
    "StructuredDAgger",
    "SysIDAlgorithm",
    "ThriftyDAgger",
    "make_beta_schedule",
]
