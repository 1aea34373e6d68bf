"""System identification trainers: DAgger, Batch and Abbeel's (§4.3), optimistic (§5.1-5.2)."""

from dagger_gym.trainers.sysid.algorithms import (
    MODEL_CLASSES,
    AbbeelSysID,
    BatchSysID,
    DAggerSysID,
    SysIDAlgorithm,
)
from dagger_gym.trainers.sysid.optimistic import OptimisticSysID

__all__ = [
    "MODEL_CLASSES",
    "AbbeelSysID",
    "BatchSysID",
    "DAggerSysID",
    "OptimisticSysID",
    "SysIDAlgorithm",
]
