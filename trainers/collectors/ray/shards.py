"""A worker's part of a round (:class:`Shard`) and how the driver merges shards into D.

Rows carry their vectorised step within the round and their env's global index, so that the
driver can put them back in the order a local VecEnv of all the envs records them: a seeded
Ray run's dataset is then the local run's, row for row.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Shard", "merge_shards"]


@dataclass
class Shard:
    """One worker's part of a round, in the order it collected it.

    ``step_index[r]`` is the vectorised step (within the round) of row r and ``env_index[r]``
    its env's global index: the driver interleaves the shards by (step, env), the order in
    which a local VecEnv of all the envs records them.
    """

    observations: Any
    actions: np.ndarray
    episodes: np.ndarray
    steps: np.ndarray
    weights: np.ndarray | None
    costs: np.ndarray | None
    step_index: np.ndarray
    env_index: np.ndarray
    steps_collected: int
    expert_actions_executed: int
    episode_counts: np.ndarray
    """Each env's episode count at the round's end (the driver keeps it for a restart)."""
    episode_infos: list[dict[str, Any]] = field(default_factory=list)
    """The ``info["episode"]`` of every episode that ended (SB3's ``ep_info_buffer``)."""
    simulated_steps: int = 0
    """Steps spent in this round's rollouts (SEARN, AggreVaTe)."""

    def __len__(self) -> int:
        return len(self.actions)


def merge_shards(shards: list[Shard]) -> dict[str, Any] | None:
    """The shards' rows interleaved by (step, env), as ``AggregatedDataset.extend``'s keywords.

    That is the order a local VecEnv of all the envs records them in. None for no rows.
    """
    shards = [shard for shard in shards if len(shard)]
    if not shards:
        return None
    step_index = np.concatenate([shard.step_index for shard in shards])
    env_index = np.concatenate([shard.env_index for shard in shards])
    order = np.lexsort((env_index, step_index))
    if not len(order):
        return None

    def joined(name: str) -> np.ndarray:
        return np.concatenate([getattr(shard, name) for shard in shards])[order]

    first = shards[0].observations
    if isinstance(first, dict):
        observations: Any = {
            key: np.concatenate([shard.observations[key] for shard in shards])[order]
            for key in first
        }
    else:
        observations = joined("observations")
    return {
        "observations": observations,
        "actions": joined("actions"),
        "episodes": joined("episodes"),
        "steps": joined("steps"),
        "weights": None if shards[0].weights is None else joined("weights"),
        "costs": None if shards[0].costs is None else joined("costs"),
    }
