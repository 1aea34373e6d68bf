"""The one error type of the dataset package."""

from __future__ import annotations

__all__ = ["DatasetError"]


class DatasetError(ValueError):
    """A dataset file or a batch of samples that does not fit the dataset.

    A ``ValueError``, so code that caught ``ValueError`` before keeps working; the message names
    the file (or the dataset) and what is wrong with it.
    """
