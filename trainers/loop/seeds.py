"""The run's collection seed, from which every round's random streams are drawn."""

from __future__ import annotations

import numpy as np

__all__ = ["collection_seed"]


def collection_seed(seed: int | None) -> int:
    """The seed of the collection streams: the trainer's, or fresh entropy without one."""
    if seed is None:
        return int(np.random.SeedSequence().entropy % 2**63)  # type: ignore[operator]
    return int(seed) % 2**63
