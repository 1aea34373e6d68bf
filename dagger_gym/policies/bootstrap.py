"""The online bootstrap of a growing dataset: a Poisson(1) weight per member and row.

Each member of an :class:`~dagger_gym.policies.ensemble.EnsemblePolicy` is trained on its own
bootstrap resample of the aggregated data; the online bootstrap of Oza & Russell (2001) gives
each (member, row) a Poisson(1) weight, drawn once per row, whatever the order rows are asked for.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BootstrapTable", "bootstrap_weights"]

_BLOCK = 1024
"""Rows of bootstrap weights drawn at a time by :class:`BootstrapTable` (one generator each)."""


def bootstrap_weights(
    n_members: int, n_rows: int, rng: np.random.Generator | int | None = None
) -> np.ndarray:
    """Online-bootstrap weights: one Poisson(1) draw per member and row (Oza & Russell).

    A row's weight ``k`` counts how often the sample appears in the member's bootstrap
    resample; as the dataset grows the Poisson(1) draws approximate resampling with
    replacement, without redrawing the rows already seen.

    Args:
        n_members: Number of members K.
        n_rows: Number of rows (samples).
        rng: The generator (or a seed for one).

    Returns:
        A float32 array of shape (K, n_rows) of non-negative integers.
    """
    generator = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    return generator.poisson(1.0, size=(n_members, n_rows)).astype(np.float32)


class BootstrapTable:
    """Bootstrap weights of a growing dataset: a fixed (K,) column of weights per row.

    Rows are drawn in blocks of :data:`_BLOCK`, each block from a generator seeded by the
    table's key and the block's index, so a row's weights depend only on the seed and the row:
    not on the order in which rows were asked for or on how the table grew.

    Args:
        n_members: Number of members K.
        seed: Seed of the weights (None: fresh entropy, recorded in :meth:`state`).
    """

    def __init__(self, n_members: int, seed: int | None = None) -> None:
        if isinstance(n_members, bool) or not isinstance(n_members, int | np.integer):
            raise ValueError(f"n_members must be a positive integer, got {n_members!r}.")
        if n_members < 1:
            raise ValueError(f"n_members must be a positive integer, got {n_members}.")
        self.n_members = int(n_members)
        self._key = np.random.SeedSequence(seed).generate_state(4).astype(np.uint32)
        self._weights = np.zeros((self.n_members, 0), dtype=np.float32)

    def __len__(self) -> int:
        """Number of rows drawn so far (a multiple of the block size)."""
        return int(self._weights.shape[1])

    def _block(self, index: int) -> np.ndarray:
        entropy = [int(word) for word in self._key] + [int(index)]
        return bootstrap_weights(self.n_members, _BLOCK, np.random.default_rng(entropy))

    def _grow(self, n_rows: int) -> None:
        have = len(self) // _BLOCK
        need = -(-n_rows // _BLOCK)
        if need > have:
            blocks = [self._block(index) for index in range(have, need)]
            self._weights = np.concatenate([self._weights, *blocks], axis=1)

    def weights(self, rows: np.ndarray) -> np.ndarray:
        """The (K, len(rows)) weights of the dataset rows ``rows``, drawing new rows as needed.

        Args:
            rows: Non-negative integer row indices (any order, repeats allowed).

        Returns:
            A float32 array of shape (K, len(rows)).

        Raises:
            ValueError: For non-integer or negative indices.
        """
        index = np.asarray(rows).reshape(-1)
        if index.size and not np.issubdtype(index.dtype, np.integer):
            raise ValueError(f"rows must be integer row indices, got dtype {index.dtype}.")
        index = index.astype(np.int64, copy=False)
        if index.size == 0:
            return np.zeros((self.n_members, 0), dtype=np.float32)
        if index.min() < 0:
            raise ValueError(f"rows must be non-negative row indices, got {int(index.min())}.")
        self._grow(int(index.max()) + 1)
        return self._weights[:, index]

    def state(self) -> dict[str, np.ndarray]:
        """The table as plain numpy arrays (``key``: uint32 seed words, ``weights``: (K, rows))."""
        return {"key": self._key.copy(), "weights": self._weights.copy()}

    @classmethod
    def from_state(cls, state: dict[str, np.ndarray]) -> BootstrapTable:
        """The table saved by :meth:`state` (rows drawn later continue its stream).

        Raises:
            ValueError: For arrays that are not a table's.
        """
        key = np.asarray(state["key"])
        weights = np.asarray(state["weights"], dtype=np.float32)
        if key.shape != (4,) or weights.ndim != 2 or weights.shape[0] < 1:
            raise ValueError(
                "A bootstrap table's state is {'key': (4,) uint32, 'weights': (K, rows)}, got "
                f"key {key.shape} and weights {weights.shape}."
            )
        if weights.shape[1] % _BLOCK:
            raise ValueError(
                f"A bootstrap table holds whole blocks of {_BLOCK} rows, got {weights.shape[1]}."
            )
        table = cls(int(weights.shape[0]))
        table._key = key.astype(np.uint32)
        table._weights = weights.copy()
        return table
