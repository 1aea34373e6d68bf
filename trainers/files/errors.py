"""The error of every trainer file the library cannot read: it names the file and the fix."""

from __future__ import annotations

__all__ = ["ModelFileError"]


class ModelFileError(ValueError):
    """A model file the safe load cannot read; the message names the file and the fix.

    Attributes:
        path: The file, as given or as resolved (with ``.zip`` added).
    """

    def __init__(self, path: str, message: str) -> None:
        super().__init__(message)
        self.path = path
