"""Checkpoints of a run: the aggregated dataset and the model, written after every round.

A run started with ``checkpoint_dir=...`` writes ``dataset.npz`` and then ``model.zip`` there
at the end of every round, each to a unique temporary file in the same folder, flushed and
renamed over the old one, so that a killed run (or a second writer) never leaves a partial
file behind: the folder always holds the last complete round (the dataset may be one round
ahead of the model, and :meth:`~dagger_gym.trainers.ImitationAlgorithm.load_dataset` drops
that round). :func:`checkpoint_files` finds what :meth:`resume` needs and says plainly when a
folder holds nothing to resume.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from dagger_gym.atomic import atomic_file, remove_temporaries

__all__ = [
    "DATASET_FILE",
    "MODEL_FILE",
    "NothingToResumeError",
    "check_checkpoint_dir",
    "checkpoint_files",
    "remove_stale_temporaries",
    "write_checkpoint",
]

MODEL_FILE = "model.zip"
DATASET_FILE = "dataset.npz"
_MODEL_TEMPORARY_PREFIX = ".model."  # earlier releases' temporary model files


class NothingToResumeError(FileNotFoundError):
    """A checkpoint folder that holds no complete round."""


def check_checkpoint_dir(path: str | os.PathLike[str] | None) -> str | None:
    """Validate ``checkpoint_dir`` before any data is collected.

    Raises:
        ValueError: If the path exists and is not a folder.
    """
    if path is None:
        return None
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise ValueError(
            f"checkpoint_dir {str(folder)!r} is a file, not a folder: pass a folder to write "
            "dataset.npz and model.zip into (it is created if missing)."
        )
    return str(folder)


def write_checkpoint(model: Any, folder: str | os.PathLike[str]) -> None:
    """Write ``model``'s dataset, then the model, into ``folder`` (each atomically).

    The dataset goes first: a run killed between the two leaves a dataset one round ahead of
    the model, which ``load_dataset`` cuts back to the model's last round, never the reverse.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    model.save_dataset(folder / DATASET_FILE)
    with atomic_file(folder / MODEL_FILE) as handle:
        model.save(handle)


def checkpoint_files(folder: str | os.PathLike[str]) -> tuple[Path, Path | None]:
    """The model and dataset files of a checkpoint folder.

    Returns:
        ``(model.zip, dataset.npz or None)``; the dataset is None when the run collected nothing
        that was saved (the model alone is resumable: it continues with an empty dataset).

    Raises:
        NothingToResumeError: If the folder does not exist or holds no ``model.zip`` (a run
            stopped before its first round was complete), saying so.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise NothingToResumeError(
            f"Nothing to resume: {str(folder)!r} is not a folder. Pass the checkpoint_dir the "
            "run was started with."
        )
    model_path = folder / MODEL_FILE
    if not model_path.is_file():
        partial = " (it holds a dataset but no model)" if (folder / DATASET_FILE).exists() else ""
        raise NothingToResumeError(
            f"Nothing to resume in {str(folder)!r}: no {MODEL_FILE}{partial}. The run was stopped "
            "before its first round was complete; start it again with the same arguments."
        )
    dataset_path = folder / DATASET_FILE
    return model_path, dataset_path if dataset_path.is_file() else None


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporary files a killed writer left in ``folder``; returns them."""
    removed = remove_temporaries(folder, MODEL_FILE) + remove_temporaries(folder, DATASET_FILE)
    # The names earlier releases gave their temporary files:
    for path in Path(folder).glob(f"{_MODEL_TEMPORARY_PREFIX}*.tmp.zip"):
        path.unlink(missing_ok=True)
        removed.append(path)
    for path in Path(folder).glob(".*.tmp*"):
        if path.is_file() and DATASET_FILE.split(".")[0] in path.name:
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed
