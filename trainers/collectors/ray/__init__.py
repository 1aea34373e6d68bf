"""Collection and expert labelling on Ray: past one machine, with faults survived.

``DAgger(..., collector="ray", num_workers=4)`` collects each round in Ray actors
(:class:`~dagger_gym.trainers.collectors.ray.worker.CollectionWorker`), each holding its share of
the training envs and the expert;
:class:`~dagger_gym.trainers.collectors.ray.collector.RayCollector` drives them with the local
:class:`~dagger_gym.trainers.collectors.local.RoundCollector`'s interface. Ray is the ``[ray]``
extra: ``pip install "dagger-gym[ray]"``.
"""

from __future__ import annotations

from dagger_gym.trainers.collectors.ray.cluster import (
    RayCollectorError,
    RayUnreachable,
    connect,
    import_ray,
)
from dagger_gym.trainers.collectors.ray.collector import (
    CollectionFailed,
    RayCollector,
    check_collector_kwargs,
)
from dagger_gym.trainers.collectors.ray.shards import Shard, merge_shards
from dagger_gym.trainers.collectors.ray.worker import CollectionWorker

__all__ = [
    "CollectionFailed",
    "CollectionWorker",
    "RayCollector",
    "RayCollectorError",
    "RayUnreachable",
    "Shard",
    "check_collector_kwargs",
    "connect",
    "import_ray",
    "merge_shards",
]
