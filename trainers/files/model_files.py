"""Reading a model zip's structure, and the errors that name what a wrong file holds.

Only ``zipfile`` and ``json`` read the file here; nothing is unpickled. The messages say what
the file is (not a zip, a truncated zip, a dataset, another SB3 algorithm's model, an old
dagger-gym model) and what to do with it, because "wasn't a zip-file" or an unpickling
traceback leaves a user guessing.
"""

from __future__ import annotations

import collections
import dataclasses
import io
import json
import os
import pathlib
import re
import zipfile
import zlib
from typing import Any

import torch
from stable_baselines3.common import save_util

from dagger_gym.trainers.files.archive import describe_archive
from dagger_gym.trainers.files.errors import ModelFileError

__all__ = ["DESCRIPTION_ENTRY", "ModelArchive", "ModelFileError", "read_model_file"]

DESCRIPTION_ENTRY = "dagger_gym.json"
"""The zip entry holding the pickle-free description (SB3 ignores entries it does not know)."""

# (algorithm, a key SB3 saves for it and for none of the algorithms after it, more evidence);
# A2C is last: PPO has gae_lambda too, and off-policy algorithms have n_steps since SB3 2.6.
_ALGORITHM_KEYS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("PPO", "clip_range", ("n_steps", "n_epochs")),
    ("DQN", "exploration_fraction", ("target_update_interval",)),
    ("SAC", "target_entropy", ("ent_coef",)),
    ("TD3 (or DDPG)", "policy_delay", ("target_policy_noise",)),
    ("A2C", "gae_lambda", ("n_steps",)),
)
_SB3_MODULE = re.compile(r"^(stable_baselines3|sb3_contrib)\.(\w+)\.")
_FUNCTION_REPR = re.compile(r"^<function ([\w.]+)\.\w+ at 0x")
_DAGGER_GYM_KEYS = ("_round", "_learner_arg", "round_history")
_READ_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError)


def read_model_file(path: str | os.PathLike[str] | io.BufferedIOBase) -> tuple[bytes, str]:
    """The file's bytes (read once, so that the checks and the load see the same) and name.

    A path without suffix that does not exist is tried with ``.zip``, as SB3 does.
    """
    if isinstance(path, str | os.PathLike):
        _check_model_path(pathlib.Path(path))
        with save_util.open_path(pathlib.Path(path), "r", suffix="zip") as file:
            return file.read(), str(getattr(file, "name", path))
    return path.read(), str(getattr(path, "name", repr(path)))


def _check_model_path(path: pathlib.Path) -> None:
    """Refuse a path that holds no model, in one line that names what is there instead.

    Raises:
        FileNotFoundError: For a missing file (SB3 would name ``path.zip.zip``) or a folder.
    """
    if path.is_dir():
        found = sorted(p.name for p in path.glob("*.zip"))
        hint = f"pass one of its files ({', '.join(found)})" if found else "it holds no .zip"
        raise FileNotFoundError(
            f"{path} is a folder, not a model file: {hint}, or resume the run with "
            f"resume({str(path)!r})."
        )
    if path.exists() or (path.suffix != ".zip" and path.with_name(path.name + ".zip").exists()):
        return
    tried = str(path) if path.suffix == ".zip" else f"{path} (nor {path}.zip)"
    folder = path.parent if str(path.parent) else pathlib.Path(".")
    near = sorted(p.name for p in folder.glob("*.zip"))[:5] if folder.is_dir() else []
    there = f" {folder} holds: {', '.join(near)}." if near else ""
    raise FileNotFoundError(f"No model file {tried}: check the path.{there}")


@dataclasses.dataclass
class ModelArchive:
    """A model zip's entries, its SB3 ``data`` JSON and its dagger-gym description (if any)."""

    name: str
    archive: zipfile.ZipFile
    data: dict[str, Any]
    description: dict[str, Any] | None

    @classmethod
    def open(cls, raw: bytes, name: str) -> ModelArchive:
        """Check that ``raw`` is an intact model zip and read its JSON entries.

        Raises:
            ModelFileError: For a file that is not a zip, a truncated or damaged zip, or a zip
                that is not an SB3 model.
        """
        if not raw.startswith(b"PK"):
            raise ModelFileError(
                name,
                f"{name} is not a zip archive ({_looks_like(raw)}); a model file is the zip "
                "that model.save() writes.",
            )
        try:
            archive = zipfile.ZipFile(io.BytesIO(raw))
            # A cut-off model zip can end inside its policy.pth, itself a zip (torch.save):
            # zipfile then finds that inner table of contents, whose entries start mid-file.
            infos = archive.infolist()
            if infos and min(info.header_offset for info in infos) != 0:
                raise zipfile.BadZipFile("its table of contents is not the file's own")
        except _READ_ERRORS as error:
            raise ModelFileError(
                name,
                f"{name} is a truncated or damaged zip archive: it starts like a zip but its "
                f"table of contents cannot be read ({error}), as when a copy, a download or a "
                "save was cut short. Save the model again, or copy the whole file.",
            ) from error
        _check_entries(archive, name)
        names = archive.namelist()
        if "data" not in names:
            raise ModelFileError(name, _not_a_model(name, names, raw))
        data = _read_json(archive, "data", name)
        if "policy.pth" not in names:
            raise ModelFileError(
                name,
                f"{name} holds SB3's 'data' but no 'policy.pth' (the policy's weights): the file "
                "is incomplete. Save the model again.",
            )
        description = None
        if DESCRIPTION_ENTRY in names:
            description = _read_json(archive, DESCRIPTION_ENTRY, name)
        return cls(name, archive, data, description)

    def pickled_keys(self) -> list[str]:
        """The top-level keys of ``data`` that SB3 cloudpickled."""
        return [k for k, v in self.data.items() if isinstance(v, dict) and ":serialized:" in v]

    def foreign_message(self, trainer: str) -> str:
        """What a zip without a dagger-gym description holds, and how to load it."""
        policy = _policy_name(self.data)
        trust = f"{trainer}.load(path, trust_pickle=True)"
        if all(key in self.data for key in _DAGGER_GYM_KEYS):
            return (
                f"{self.name} holds a dagger-gym model (policy {policy}) saved without a "
                "pickle-free description (by an older dagger-gym, or by SB3's own save), so "
                f"loading it means unpickling it. If you trust the file, load it with {trust} "
                "and save it again: the new file loads without pickle."
            )
        algorithm, evidence = _guess_algorithm(self.data)
        use = f"{algorithm.split()[0]}.load(path)" if algorithm else "that algorithm's load()"
        what = f"of {algorithm} ({evidence})" if algorithm else "of an algorithm other than these"
        return (
            f"{self.name} looks like a Stable-Baselines3 model {what}, with policy {policy}, "
            f"not a dagger-gym {trainer}: it has no dagger-gym description. Load it with {use} "
            f"from stable_baselines3 (or sb3_contrib), or, only if you trust the file "
            f"(unpickling runs any code it holds), with {trust}."
        )

    def check_weights(self) -> None:
        """Read every ``.pth`` entry with ``weights_only=True``; refuse the file if one fails."""
        for entry in self.archive.namelist():
            if entry.endswith(".pth"):
                try:
                    torch.load(
                        io.BytesIO(self.archive.read(entry)), map_location="cpu", weights_only=True
                    )
                except Exception as error:
                    raise ModelFileError(self.name, self.weights_message(error, entry)) from error

    def weights_message(self, error: BaseException, entry: str = "a .pth entry") -> str:
        """The message for weights that ``torch.load(weights_only=True)`` refused."""
        return (
            f"{self.name}: {entry} holds more than tensors and plain containers, so "
            f"torch.load(weights_only=True) refused it ({str(error).splitlines()[0]}). The file "
            "is damaged or was built to run code; do not load it with trust_pickle=True unless "
            "you know where it comes from."
        )


def _check_entries(archive: zipfile.ZipFile, name: str) -> None:
    """Read every entry once: a flipped byte shows as a CRC or deflate error here."""
    for info in archive.infolist():
        try:
            with archive.open(info) as entry:
                while entry.read(1 << 20):
                    pass
        except _READ_ERRORS as error:
            raise ModelFileError(
                name,
                f"{name} is a damaged zip archive: its entry {info.filename!r} cannot be read "
                f"({error}). Save the model again, or copy the whole file.",
            ) from error


def _read_json(archive: zipfile.ZipFile, entry: str, name: str) -> dict[str, Any]:
    try:
        content = json.loads(archive.read(entry).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as error:
        content = error
    if not isinstance(content, dict):
        raise ModelFileError(
            name,
            f"{name}: its {entry!r} entry is not a JSON object ({content!s:.100}): the file is "
            "damaged. Save the model again.",
        )
    return content


def _looks_like(raw: bytes) -> str:
    if not raw:
        return "the file is empty"
    if raw[:1] == b"\x80":
        return "it looks like a pickle file, which this loader never opens"
    if raw.startswith(b"\x93NUMPY"):
        return "it is a NumPy .npy array"
    if raw.lstrip()[:1] in (b"{", b"["):
        return "it looks like JSON text"
    try:
        raw[:512].decode("utf-8")
    except UnicodeDecodeError:
        return f"it starts with the bytes {raw[:8]!r}"
    return "it is text"


def _not_a_model(name: str, names: list[str], raw: bytes | None = None) -> str:
    model_based = describe_archive(names, raw)
    if model_based is not None:
        return f"{name} is {model_based}(path), not an imitation model."
    if names and all(entry.endswith(".npy") for entry in names):
        kind = "a NumPy .npz archive (a dataset? read it with model.load_dataset(path))"
    elif any(entry.endswith("data.pkl") for entry in names):
        kind = "a torch.save file (a policy's .pth? read it with the policy class's load())"
    else:
        kind = f"a zip with the entries {names[:5]}"
    return f"{name} is {kind}, not a model: a model zip holds SB3's 'data' entry."


def _policy_name(data: dict[str, Any]) -> str:
    """The policy's class, read from the text fields SB3 writes next to the pickle."""
    entry = data.get("policy_class")
    if not isinstance(entry, dict):
        return "unknown"
    module = str(entry.get("__module__", "?"))
    owners = collections.Counter(
        match.group(1).rpartition(".")[0] or match.group(1)
        for value in entry.values()
        if isinstance(value, str) and (match := _FUNCTION_REPR.match(value))
    )
    return f"{module}.{owners.most_common(1)[0][0]}" if owners else f"a class of {module}"


def _guess_algorithm(data: dict[str, Any]) -> tuple[str | None, str]:
    for algorithm, signature, evidence in _ALGORITHM_KEYS:
        if signature in data:
            present = [signature, *(key for key in evidence if key in data)]
            return algorithm, f"it has {', '.join(present)}"
    entry = data.get("policy_class")
    module = str(entry.get("__module__", "")) if isinstance(entry, dict) else ""
    match = _SB3_MODULE.match(module)
    if match and match.group(2) != "common":
        return match.group(2).upper(), f"its policy comes from {module}"
    return None, ""
