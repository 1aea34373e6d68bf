"""The model-based trainers' file: one ``.npz`` archive, written atomically, read without pickle.

A system-identification trainer (and any trainer of the round loop that is not an SB3 model)
saves its settings, loop state and round history as JSON text (``config``) and its arrays in
named sections: ``model.*`` (the dynamics model, from
:meth:`~dagger_gym.sysid.models.DynamicsModel.to_arrays`), ``policy.*`` (the current
controller), ``best_policy.*`` (the best round's), and whatever else the trainer keeps
(``counts.*`` for a finite MDP). ``format`` marks the layout. The archive is a zip, so a run
folder names it ``model.zip`` like the imitation trainers' models.

Reading checks every part and raises
:class:`~dagger_gym.trainers.files.errors.ModelFileError` naming the file, what it holds
instead (an imitation model, a dataset, a damaged or cut-off archive, another trainer's file)
and what to do.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
import zlib
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from dagger_gym.atomic import atomic_file
from dagger_gym.trainers.files.errors import ModelFileError

__all__ = ["FORMAT", "describe_archive", "read_archive", "write_archive"]

FORMAT = "dagger-gym-model-based-1"
_READABLE_FORMATS = (FORMAT, "dagger-gym-sysid-1")  # the latter: files of dagger-gym 0.1.0
_READ_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError)

Sections = dict[str, dict[str, np.ndarray]]


def write_archive(
    path: str | os.PathLike[str] | BinaryIO, config: dict[str, Any], sections: Sections
) -> Path | None:
    """Write the archive to exactly ``path`` (atomically), or into an open binary file.

    Returns:
        The path written (None for a file object).
    """
    arrays: dict[str, np.ndarray] = {
        "format": np.array(FORMAT),
        "config": np.array(json.dumps(config)),
    }
    for section, values in sections.items():
        arrays.update({f"{section}.{key}": np.asarray(value) for key, value in values.items()})
    if not isinstance(path, str | os.PathLike):
        np.savez(path, **arrays)  # type: ignore[arg-type]
        return None
    with atomic_file(path) as handle:
        np.savez(handle, **arrays)  # type: ignore[arg-type]
    return Path(path)


def read_archive(path: str | os.PathLike[str], trainer: str) -> tuple[dict[str, Any], Sections]:
    """The config and the sections of an archive written by :func:`write_archive`.

    Args:
        path: The file.
        trainer: The class that reads it (named in the messages).

    Raises:
        ModelFileError: For a missing, damaged or foreign file, naming what it is.
    """
    name = str(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise ModelFileError(name, f"{name} does not exist: pass the file save() wrote.") from None
    except OSError as error:
        raise ModelFileError(name, f"{name} cannot be read: {error}.") from None
    arrays = _read_arrays(raw, name, trainer)
    marker = str(arrays.get("format", ""))
    if marker not in _READABLE_FORMATS:
        raise ModelFileError(name, _foreign(name, list(arrays), trainer))
    try:
        config = json.loads(str(arrays["config"]))
        if not isinstance(config, dict):
            raise TypeError(f"its config is a {type(config).__name__}, not a JSON object")
    except (KeyError, TypeError, ValueError) as error:
        raise ModelFileError(
            name, f"{name} is a {trainer} file whose settings are damaged ({error}). {_AGAIN}"
        ) from None
    sections: Sections = {}
    for key, value in arrays.items():
        section, dot, entry = key.partition(".")
        if dot:
            sections.setdefault(section, {})[entry] = value
    return config, sections


_AGAIN = "Save the trainer again, or use an earlier copy of the file."


def _read_arrays(raw: bytes, name: str, trainer: str) -> dict[str, np.ndarray]:
    if not raw.startswith(b"PK"):
        raise ModelFileError(
            name,
            f"{name} is not a {trainer} file: a saved trainer is a zip archive, and this file "
            f"is {'empty' if not raw else 'something else'}.",
        )
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as data:
            return {entry: np.array(data[entry]) for entry in data.files}
    except ValueError as error:
        if "pickle" in str(error).lower():  # an SB3 zip or an object array: never unpickled
            raise ModelFileError(name, _foreign(name, _entries(raw), trainer)) from None
        raise ModelFileError(name, _damaged(name, error)) from None
    except _READ_ERRORS as error:
        raise ModelFileError(name, _damaged(name, error)) from None


def _entries(raw: bytes) -> list[str]:
    try:
        return zipfile.ZipFile(io.BytesIO(raw)).namelist()
    except _READ_ERRORS:
        return []


def _damaged(name: str, error: BaseException) -> str:
    return (
        f"{name} is a truncated or damaged archive ({type(error).__name__}: {error}), as when a "
        f"copy or a save was cut short. {_AGAIN}"
    )


def describe_archive(entries: list[str], raw: bytes | None = None) -> str | None:
    """What a model-based trainer's archive holds, if ``entries`` are one's; else None.

    Used by the imitation trainers' loader to name the class that reads such a file.
    """
    if "format.npy" not in entries or "config.npy" not in entries:
        return None
    algorithm = "a model-based trainer"
    if raw is not None:
        try:
            with np.load(io.BytesIO(raw), allow_pickle=False) as data:
                algorithm = str(json.loads(str(data["config"])).get("algorithm", algorithm))
        except (*_READ_ERRORS, TypeError):
            pass
    return f"a saved {algorithm} (a system-identification trainer): load it with {algorithm}.load"


def _foreign(name: str, entries: list[str], trainer: str) -> str:
    names = {entry.removesuffix(".npy") for entry in entries}
    if "data" in names and any(entry.endswith(".pth") for entry in entries):
        kind = (
            "an imitation model (SB3's zip, as DAgger or BC save it): load it with that "
            "trainer's load, e.g. DAgger.load(path)"
        )
    elif {"header", "actions"} <= names:
        kind = "an aggregated dataset of an imitation trainer: read it with load_dataset(path)"
    elif {"states", "next_states"} <= names:
        kind = f"a dataset of transitions: read it with {trainer}(...).load_dataset(path)"
    else:
        kind = f"a zip with the entries {entries[:5]}"
    return f"{name} is {kind}, not a saved {trainer}."
