"""The random draws of a round's collection: one stream per env, seeded by (seed, round, env).

Every random choice collection makes for an env comes from that env's own stream: DAgger's
mixing draw (beta_i, Algorithm 4.1), a mixture's component (SMILe §4.1, SEARN §3.4), the states
SEARN and AggreVaTe roll out and the action AggreVaTe explores, and the continuation's draws
inside those rollouts. The draws of env j therefore do not depend on which other envs share its
process: a Ray worker that holds envs 4-7 of 8 draws for them exactly what a local VecEnv of 8
envs draws (:mod:`dagger_gym.trainers.collectors.ray`), and a resumed run draws what an
uninterrupted one would have, since a round's streams depend only on the seed, the round and the
env.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dagger_gym.trainers.loop.seeds import collection_seed

__all__ = ["EnvDraws", "collection_seed"]


class EnvDraws:
    """One round's random streams, one per env of a collector.

    Args:
        seed: The run's collection seed (:func:`collection_seed`).
        round_number: The round (1-based).
        env_indices: The envs' indices in the whole training VecEnv (a worker holds a slice).
    """

    def __init__(self, seed: int, round_number: int, env_indices: Sequence[int]) -> None:
        self.generators = [
            np.random.default_rng([int(seed), int(round_number), int(index)])
            for index in env_indices
        ]

    def __len__(self) -> int:
        return len(self.generators)

    def uniform(self, rows: np.ndarray | None = None) -> np.ndarray:
        """One uniform draw in [0, 1) from each env's stream (or from the envs ``rows``)."""
        chosen = range(len(self.generators)) if rows is None else rows
        return np.array([self.generators[int(row)].random() for row in chosen])

    def integers(self, high: int, rows: np.ndarray) -> np.ndarray:
        """One integer in [0, high) from the stream of each env in ``rows``."""
        return np.array([self.generators[int(row)].integers(high) for row in rows], dtype=np.int64)

    def stream(self, row: int) -> np.random.Generator:
        """Env ``row``'s generator (the continuation of its rollouts draws from it)."""
        return self.generators[int(row)]
