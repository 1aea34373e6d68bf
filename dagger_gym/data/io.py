"""The dataset file: a ``numpy.savez`` archive, written atomically and read without pickle.

Layout (``format_version`` 1): ``header`` (a JSON string: ``format_version``, ``is_dict``,
``n_costs``, ``observation_space``, ``action_space``), ``obs/<key>`` (``obs/`` for a non-Dict
space), ``actions``, ``meta/round``, ``meta/episode``, ``meta/step``, ``meta/weight`` and, with
``n_costs``, ``costs``. Reading checks every part and names the file in each error.
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from pathlib import Path
from types import EllipsisType
from typing import Any

import gymnasium as gym
import numpy as np

from dagger_gym.atomic import atomic_file
from dagger_gym.data.errors import DatasetError
from dagger_gym.data.spaces import observation_layout, space_from_json, space_to_json
from dagger_gym.data.validation import META_FIELDS, DatasetArrays, check_spaces, validate_arrays

__all__ = [
    "FORMAT_VERSION",
    "read_dataset_file",
    "write_dataset_file",
]

FORMAT_VERSION = 1
_NPZ_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")  # a zip's first entry, or an empty zip
_NPY_MAGIC = b"\x93NUMPY"
_REWRITE = "Write it again with AggregatedDataset.save, or use an earlier copy."


def write_dataset_file(arrays: DatasetArrays, path: str | os.PathLike[str]) -> Path:
    """Write the columns to ``path`` (``.npz`` appended when missing), atomically.

    Through :func:`~dagger_gym.atomic.atomic_file`: readers see the old file or the new one,
    never a part.

    Returns:
        The path written.
    """
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    entries = {f"obs/{key}": value for key, value in arrays.observations.items()}
    entries["actions"] = arrays.actions
    entries.update({f"meta/{name}": arrays.meta[name] for name in META_FIELDS})
    if arrays.costs is not None:
        entries["costs"] = arrays.costs
    header = {
        "format_version": FORMAT_VERSION,
        "is_dict": isinstance(arrays.observation_space, gym.spaces.Dict),
        "n_costs": arrays.n_costs,
        "observation_space": space_to_json(arrays.observation_space),
        "action_space": space_to_json(arrays.action_space),
    }
    entries["header"] = np.array(json.dumps(header))
    with atomic_file(path) as handle:
        # The stubs let **entries reach savez's allow_pickle (a bool in newer NumPy); passing it
        # would store an array named allow_pickle with the older NumPy this package supports.
        np.savez(handle, **entries)  # type: ignore[arg-type]
    return path


def read_dataset_file(
    path: str | os.PathLike[str],
    observation_space: gym.Space[Any] | None = None,
    action_space: gym.Space[Any] | None = None,
    n_costs: int | EllipsisType | None = ...,
) -> DatasetArrays:
    """Read and check a file written by :func:`write_dataset_file` (``allow_pickle=False``).

    Args:
        path: The file (``.npz`` may be left out).
        observation_space: The space the data must fit (and is then given); default: the
            file's own.
        action_space: Likewise for the labels.
        n_costs: The cost-vector length required (``...``: whatever the file holds).

    Returns:
        The checked columns.

    Raises:
        FileNotFoundError: If there is no such file.
        DatasetError: If the file is not a dataset, is damaged, or does not fit.
    """
    path = _resolve(Path(path))
    entries = _read_entries(path)
    header = _read_header(path, entries)
    stored_obs = _header_space(path, header, "observation_space")
    stored_actions = _header_space(path, header, "action_space")
    stored_n_costs = header.get("n_costs")
    if stored_n_costs is not None and (not isinstance(stored_n_costs, int) or stored_n_costs < 1):
        raise DatasetError(f"{path}: the header's n_costs is {stored_n_costs!r}, not a count.")
    check_spaces(
        stored_obs,
        stored_actions,
        stored_n_costs,
        observation_space,
        action_space,
        n_costs,
        f"The dataset {path}",
    )
    obs_keys = [f"obs/{key}" for key in observation_layout(stored_obs)]
    required = [*obs_keys, "actions", *(f"meta/{name}" for name in META_FIELDS)]
    if stored_n_costs is not None:
        required.append("costs")
    missing = [name for name in required if name not in entries]
    if missing:
        raise DatasetError(
            f"{path}: the arrays {missing} are missing (the file holds {sorted(entries)}); it "
            f"was edited or written by another program. {_REWRITE}"
        )
    arrays = DatasetArrays(
        observation_space=observation_space or stored_obs,
        action_space=action_space or stored_actions,
        n_costs=stored_n_costs,
        observations={name[len("obs/") :]: entries[name] for name in obs_keys},
        actions=entries["actions"],
        meta={name: entries[f"meta/{name}"] for name in META_FIELDS},
        costs=entries.get("costs"),
    )
    validate_arrays(arrays, str(path))
    return arrays


def _resolve(path: Path) -> Path:
    if not path.exists() and path.with_name(path.name + ".npz").exists():
        path = path.with_name(path.name + ".npz")
    if not path.exists():
        raise FileNotFoundError(f"No dataset file at {path} (nor {path.name}.npz beside it).")
    if path.is_dir():
        raise DatasetError(
            f"{path} is a folder, not a dataset file; pass the .npz inside it (a checkpoint "
            "folder holds dataset.npz)."
        )
    return path


def _read_entries(path: Path) -> dict[str, np.ndarray]:
    with open(path, "rb") as handle:
        start = handle.read(64)
    if not start:
        raise DatasetError(
            f"{path} is empty (0 bytes): its writer stopped before writing anything. {_REWRITE}"
        )
    if start.startswith(_NPY_MAGIC):
        raise DatasetError(
            f"{path} is a single .npy array, not a dataset: a dataset is the .npz archive that "
            "AggregatedDataset.save writes (observations, labels, rounds, episodes, steps)."
        )
    if not start.startswith(_NPZ_MAGIC):
        kind = "text" if _looks_like_text(start) else "binary data"
        raise DatasetError(
            f"{path} is not an .npz archive (it holds {kind} starting {start[:16]!r}); a "
            "dataset is the .npz file AggregatedDataset.save writes."
        )
    try:
        with np.load(path, allow_pickle=False) as archive:
            # Reading each member in full also checks its CRC: damage shows here, not later.
            return {name: archive[name] for name in archive.files}
    except ValueError as exc:
        if "allow_pickle" not in str(exc):
            raise _damaged(path, exc) from exc
        raise DatasetError(
            f"{path} holds pickled Python objects, which are never loaded (a dataset file must "
            "not run code); a dataset holds plain numeric arrays only."
        ) from exc
    except (zipfile.BadZipFile, EOFError, OSError, zlib.error, KeyError) as exc:
        raise _damaged(path, exc) from exc


def _damaged(path: Path, exc: BaseException) -> DatasetError:
    return DatasetError(
        f"{path} is truncated or damaged ({type(exc).__name__}: {exc}): the archive cannot be "
        f"read whole, most likely because its writer was interrupted. {_REWRITE}"
    )


def _looks_like_text(start: bytes) -> bool:
    try:
        text = start.decode("utf-8")
    except UnicodeDecodeError:
        return False
    return all(char.isprintable() or char.isspace() for char in text)


def _read_header(path: Path, entries: dict[str, np.ndarray]) -> dict[str, Any]:
    if "header" not in entries:
        raise DatasetError(
            f"{path} is an .npz archive but not a dagger-gym dataset: it has no 'header' entry "
            f"(it holds {sorted(entries)[:10]}). Datasets are written by AggregatedDataset.save."
        )
    raw = entries["header"]
    if raw.ndim != 0 or raw.dtype.kind not in "US":
        raise DatasetError(
            f"{path}: its header is a {raw.dtype} array of shape {raw.shape}, not a JSON string."
        )
    try:
        header = json.loads(str(raw))
    except json.JSONDecodeError as exc:
        raise DatasetError(
            f"{path}: its header is not JSON ({exc}: {str(raw)[:60]!r}); the file was damaged "
            f"or edited. {_REWRITE}"
        ) from exc
    if not isinstance(header, dict):
        raise DatasetError(f"{path}: its header is JSON but not an object: {str(raw)[:60]!r}.")
    version = header.get("format_version")
    if version != FORMAT_VERSION:
        if isinstance(version, int) and version > FORMAT_VERSION:
            fix = "it was written by a newer dagger-gym: upgrade (pip install -U dagger-gym)."
        else:
            fix = "no dagger-gym writes that version; the file was damaged or edited."
        raise DatasetError(
            f"{path}: unknown format_version {version!r} (this dagger-gym reads version "
            f"{FORMAT_VERSION}); {fix}"
        )
    return header


def _header_space(path: Path, header: dict[str, Any], name: str) -> gym.Space[Any]:
    if name not in header:
        raise DatasetError(f"{path}: its header has no {name}. {_REWRITE}")
    try:
        return space_from_json(header[name])
    except DatasetError as exc:
        raise DatasetError(f"{path}: the header's {name} {exc}. {_REWRITE}") from exc
