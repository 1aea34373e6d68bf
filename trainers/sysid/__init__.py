"""System identification trainers: DAgger, Batch, Abbeel's (§4.3), optimistic, subspace (§5).

The subspace trainers (Algorithm 5.3) learn from histories when the observation is not the state.
"""

from dagger_gym.trainers.sysid.algorithms import (
    MODEL_CLASSES,
    AbbeelSysID,
    BatchSysID,
    DAggerSysID,
    SysIDAlgorithm,
)
from dagger_gym.trainers.sysid.compression import DAggerModelCompression
from dagger_gym.trainers.sysid.optimistic import OptimisticSysID
from dagger_gym.trainers.sysid.subspace import BatchSubspaceID, DAggerSubspaceID, SubspaceSysID

__all__ = [
    "MODEL_CLASSES",
    "AbbeelSysID",
    "BatchSubspaceID",
    "BatchSysID",
    "DAggerModelCompression",
    "DAggerSubspaceID",
    "DAggerSysID",
    "OptimisticSysID",
    "SubspaceSysID",
    "SysIDAlgorithm",
]
