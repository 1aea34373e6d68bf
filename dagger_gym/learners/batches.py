"""Minibatches of the aggregated dataset as torch tensors, without a per-step numpy round trip.

A gradient step used to fancy-index every numpy column and convert each piece with
``torch.as_tensor``; at a batch of 64 that Python overhead is a visible share of a step on a
small MLP. :class:`DatasetTensors` wraps the dataset's columns once as tensors that share their
memory (``torch.from_numpy``: no copy, so a column edited in place is seen at once) and gathers a
batch with ``index_select``. The wrap is redone only when the dataset grows or is replaced, since
growing may move a column to a new buffer.
"""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np
import torch

from dagger_gym.data import AggregatedDataset

__all__ = ["DatasetTensors"]


def _is_integer(tensor: torch.Tensor) -> bool:
    return not tensor.is_floating_point() and not tensor.is_complex() and tensor.dtype != torch.bool


class DatasetTensors:
    """Zero-copy tensor views of a dataset's columns and batches gathered from them.

    Batches match :func:`~dagger_gym.learners.losses.batch_to_torch` of ``dataset.get(indices)``
    value for value and dtype for dtype: observations keep theirs, integer actions become int64,
    everything else float32.
    """

    def __init__(self) -> None:
        self._dataset: weakref.ReferenceType[AggregatedDataset] | None = None
        self._length = -1
        self._columns: dict[str, Any] = {}

    def __getstate__(self) -> dict[str, Any]:
        # The views are a cache: a copy (pickled or deep-copied learner) rebuilds its own.
        return {"_dataset": None, "_length": -1, "_columns": {}}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    def columns(self, dataset: AggregatedDataset) -> dict[str, Any]:
        """The columns as CPU tensors sharing the numpy buffers (``obs`` may be a dict)."""
        current = self._dataset() if self._dataset is not None else None
        if current is not dataset or self._length != len(dataset):
            views = dataset.get(slice(0, len(dataset)))
            self._columns = {
                key: (
                    {name: torch.from_numpy(np.asarray(v)) for name, v in value.items()}
                    if isinstance(value, dict)
                    else torch.from_numpy(np.asarray(value))
                )
                for key, value in views.items()
            }
            self._dataset = weakref.ref(dataset)
            self._length = len(dataset)
        return self._columns

    def batch(
        self, dataset: AggregatedDataset, indices: np.ndarray, device: torch.device
    ) -> dict[str, Any]:
        """The samples ``indices`` (in that order) as tensors on ``device``.

        Args:
            dataset: The dataset.
            indices: Sample indices.
            device: Where the batch goes (the columns stay on the CPU, so memory on an
                accelerator holds one batch, not the dataset).

        Returns:
            ``obs``, ``actions``, ``weights``, ``steps`` (and ``costs`` if stored), and
            ``rows``: the sample indices (an ensemble's bootstrap weights are per row).
        """
        columns = self.columns(dataset)
        index = torch.from_numpy(np.asarray(indices, dtype=np.int64))
        out: dict[str, Any] = {"rows": index}
        for key, column in columns.items():
            if isinstance(column, dict):
                out[key] = {name: v.index_select(0, index).to(device) for name, v in column.items()}
                continue
            picked = column.index_select(0, index)
            if key == "obs":
                out[key] = picked.to(device)
            elif key == "actions" and _is_integer(picked):
                out[key] = picked.to(device=device, dtype=torch.int64)
            else:
                out[key] = picked.to(device=device, dtype=torch.float32)
        return out
