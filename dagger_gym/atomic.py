"""The one atomic writer of the project: every file dagger-gym writes goes through it.

A file is written to a temporary file with a unique name in the target's folder, flushed to
disk, given the mode a new file gets (``0666`` less the umask, as ``open`` would; ``mkstemp``
makes ``0600``), renamed over the target and its folder flushed. Readers see the old file or the
new one, never a part; a run killed mid-write leaves at most a hidden ``.<name>.*.tmp`` file,
which :func:`remove_temporaries` deletes; two writers of one path never share a temporary file
(the last rename wins, whole).

It imports nothing of the project, so that every layer (datasets, dynamics models, envs'
corpora, trainers' checkpoints and model zips) can use it.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

__all__ = ["atomic_file", "fsync_folder", "new_file_mode", "remove_temporaries"]

_TEMPORARY_SUFFIX = ".tmp"


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike[str]) -> Iterator[BinaryIO]:
    """Open a temporary file that replaces ``path`` when the ``with`` block ends without error.

    Example:
        >>> import numpy as np, tempfile, pathlib
        >>> target = pathlib.Path(tempfile.mkdtemp()) / "x.npz"
        >>> with atomic_file(target) as handle:
        ...     np.savez(handle, x=np.arange(3))
        >>> np.load(target)["x"].tolist()
        [0, 1, 2]

    Args:
        path: The file to write (its folder is created if missing).

    Yields:
        A binary handle to write to. If the block raises, the target is left as it was and
        the temporary file is removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor, temporary = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.name}.", suffix=_TEMPORARY_SUFFIX
    )
    try:
        with os.fdopen(descriptor, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(temporary, new_file_mode())
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise
    fsync_folder(path.parent)


def remove_temporaries(folder: str | os.PathLike[str], name: str) -> list[Path]:
    """Delete the temporary files a killed writer of ``folder/name`` left behind; returns them."""
    removed = []
    for path in Path(folder).glob(f".{name}.*{_TEMPORARY_SUFFIX}"):
        if path.is_file():
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


def new_file_mode() -> int:
    """The mode ``open`` gives a new file (0666 less the umask)."""
    # os.umask can only be read by setting it, which races with other threads; Linux shows it.
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except OSError:
        pass
    return 0o644


def fsync_folder(folder: str | os.PathLike[str]) -> None:
    """Flush a folder's entries, so that a rename into it survives a power loss (POSIX)."""
    if os.name != "posix":
        return
    descriptor = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)
