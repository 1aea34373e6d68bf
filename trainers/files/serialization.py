"""Model zips that load without unpickling anything (docs/architecture.md, "Files").

SB3's zip (``stable_baselines3.common.save_util``) keeps every attribute that is not plain JSON
as a cloudpickle (``":serialized:"``): the spaces, ``lr_schedule``, ``policy_class``,
``policy_kwargs`` holding classes, ``_last_obs``, ``ep_info_buffer``, ``_rng``... so that
``load`` of a file from someone else runs whatever code it carries. :class:`SafeSerialization`
keeps SB3's layout and adds one entry, ``dagger_gym.json``: the trainer's class, the versions,
the trainer's plain constructor arguments, and a pickle-free form
(:mod:`dagger_gym.trainers.files.safe_values`) of every key SB3 pickled. ``load`` reads the zip with
``zipfile`` and ``json``, rebuilds those keys and hands them to SB3's ``load`` as
``custom_objects``, which SB3 uses *instead of* unpickling; the weights are read by SB3 with
``torch.load(weights_only=True)`` (checked; see :func:`sb3_loads_weights_only`).

What the pickle-free load restores, per pickled key:

- ``observation_space``, ``action_space``: rebuilt exactly (Discrete with start, Box with its
  bounds, shape and dtype, MultiDiscrete, MultiBinary, Dict and Tuple, nested). The spaces'
  own random generators are not kept (SB3 reseeds them with the model's seed).
- ``policy_class``, ``policy_kwargs``, ``component_class``, ``component_kwargs`` (composite
  policies): classes are import paths, imported only from the allow-list of
  :data:`~dagger_gym.trainers.files.safe_values.ALLOWED_CLASS_MODULES`.
- ``learning_rate``: a float, or SB3's ``ConstantSchedule``/``LinearSchedule``. Any other
  callable cannot be saved pickle-free: ``save`` warns, and such a file loads only with
  ``trust_pickle=True``. ``lr_schedule`` is rebuilt from ``learning_rate``, as SB3's
  ``_setup_model`` does anyway.
- ``_rng``, ``ep_info_buffer``, ``ep_success_buffer``, numpy values, tuples: restored exactly.
- ``_last_obs``, ``_last_original_obs``, ``_last_episode_starts``: reset to None, so that the
  next ``learn`` starts from a reset env, as SB3's ``load(env=..., force_reset=True)`` (the
  default) does anyway; the env's state is never in the file.
- Anything else that only pickle can hold (a learner or beta schedule given as an object, a
  callable in ``policy_kwargs``, a class outside the allow-list) is recorded as unsafe, with
  the reason: ``save`` warns, and the safe load refuses with that reason.
"""

from __future__ import annotations

import functools
import inspect
import io
import json
import os
import pathlib
import pickle
import warnings
import zipfile
from collections.abc import Iterable
from typing import Any, TypeVar

import stable_baselines3
import torch
from stable_baselines3.common import save_util
from stable_baselines3.common import utils as sb3_utils
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.type_aliases import GymEnv

from dagger_gym import __version__
from dagger_gym.trainers.files.model_files import (
    DESCRIPTION_ENTRY,
    ModelArchive,
    ModelFileError,
    read_model_file,
)
from dagger_gym.trainers.files.safe_values import UnsafeValueError, decode_value, encode_value

__all__ = ["FORMAT_VERSION", "ModelFileError", "SafeSerialization", "sb3_loads_weights_only"]

FORMAT_VERSION = 1
"""Version of the ``dagger_gym.json`` layout; files of a newer layout are refused."""

RESET_KEYS = ("_last_obs", "_last_original_obs", "_last_episode_starts")
"""Pickled runtime state that the safe load sets to None (the next ``learn`` resets the env)."""

REBUILT_KEYS = ("lr_schedule",)
"""Pickled keys rebuilt from other attributes (``lr_schedule`` from ``learning_rate``)."""

_NOT_CONSTRUCTOR_DATA = {"self", "policy", "env", "expert", "device", "policy_kwargs"}
_TRUST_HINT = (
    "Load it with {cls}.load(path, trust_pickle=True) only if you trust the file: unpickling "
    "runs whatever code it holds."
)

SelfSafe = TypeVar("SelfSafe", bound="SafeSerialization")


@functools.cache
def sb3_loads_weights_only() -> bool:
    """Whether the installed SB3 reads a zip's ``.pth`` files with ``weights_only=True``.

    SB3 2.x does; where it cannot be confirmed, the safe load first reads every ``.pth`` file
    itself with ``weights_only=True`` and refuses the file if that fails, so that SB3's own
    read then meets only tensors and plain containers.
    """
    try:
        source = inspect.getsource(save_util.load_from_zip_file)
    except (OSError, TypeError):
        return False
    return "weights_only=True" in source


class SafeSerialization:
    """Mixin of an SB3 algorithm (first in the bases) whose zips load without unpickling.

    ``save`` writes SB3's zip plus a pickle-free description; ``load`` rebuilds the model from
    it and refuses, with a :class:`ModelFileError` naming the file and the fix, files it cannot
    load safely: damaged or truncated zips, files that are not zips, other SB3 algorithms'
    models, another trainer's models, and files whose pickled keys are not described.
    """

    verbose: int

    def save(
        self,
        path: str | os.PathLike[str] | io.BufferedIOBase,
        exclude: Iterable[str] | None = None,
        include: Iterable[str] | None = None,
    ) -> None:
        """Save as SB3 does, plus the ``dagger_gym.json`` entry that the safe load reads.

        Args:
            path: Where to write (``.zip`` is added to a path without suffix), or a file.
            exclude: Attributes not to save, besides the default ones.
            include: Attributes to save even if excluded by default.
        """
        buffer = io.BytesIO()
        super().save(buffer, exclude=exclude, include=include)  # type: ignore[misc]
        with zipfile.ZipFile(buffer, mode="a") as archive:
            description = self._pickle_free_description(json.loads(archive.read("data")))
            archive.writestr(DESCRIPTION_ENTRY, json.dumps(description, indent=1))
        if description["unsafe"]:
            reasons = "; ".join(description["unsafe"].values())
            warnings.warn(
                f"{type(self).__name__}.save({path!r}): {reasons}. These cannot be saved "
                "pickle-free, so the file will load only with trust_pickle=True.",
                UserWarning,
                stacklevel=2,
            )
        if isinstance(path, os.PathLike):
            path = pathlib.Path(path)
        file = save_util.open_path(path, "w", verbose=self.verbose, suffix="zip")
        try:
            file.write(buffer.getvalue())
        finally:
            if isinstance(path, str | pathlib.Path):
                file.close()

    def _pickle_free_description(self, data: dict[str, Any]) -> dict[str, Any]:
        values: dict[str, Any] = {}
        unsafe: dict[str, str] = {}
        pickled = [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]
        for key in pickled:
            if key in RESET_KEYS or key in REBUILT_KEYS:
                continue
            try:
                values[key] = encode_value(self.__dict__[key])
            except UnsafeValueError as error:
                unsafe[key] = _unsafe_reason(key, str(error))
        cls = type(self)
        return {
            "format": FORMAT_VERSION,
            "dagger_gym_version": __version__,
            "stable_baselines3_version": stable_baselines3.__version__,
            "trainer": {"module": cls.__module__, "qualname": cls.__qualname__},
            "constructor_arguments": self._plain_constructor_arguments(),
            "values": values,
            "reset": [key for key in pickled if key in RESET_KEYS],
            "rebuilt": [key for key in pickled if key in REBUILT_KEYS],
            "unsafe": unsafe,
        }

    def _plain_constructor_arguments(self) -> dict[str, Any]:
        """The trainer's constructor arguments that are plain data (a record for readers)."""
        arguments: dict[str, Any] = {}
        for klass in type(self).__mro__:
            if klass is BaseAlgorithm or klass is object:
                break
            init = vars(klass).get("__init__")
            if init is None:
                continue
            for parameter in inspect.signature(init).parameters.values():
                name = parameter.name
                if parameter.kind in (parameter.VAR_KEYWORD, parameter.VAR_POSITIONAL) or (
                    name in _NOT_CONSTRUCTOR_DATA or name.startswith("_") or name in arguments
                ):
                    continue
                for attribute in (name, f"_{name}_arg", f"{name}_arg"):
                    if attribute in self.__dict__:
                        try:
                            arguments[name] = encode_value(self.__dict__[attribute])
                        except UnsafeValueError:
                            pass  # not plain data: it is in SB3's data (pickled) or not saved
                        break
        return arguments

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfSafe],
        path: str | os.PathLike[str] | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: torch.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        trust_pickle: bool = False,
        **kwargs: Any,
    ) -> SelfSafe:
        """Load a model saved by :meth:`save` without unpickling anything.

        Args:
            path: The zip (``.zip`` is tried after a path without suffix), or a file.
            env: The env to run the model on (checked against the saved spaces).
            device: Torch device.
            custom_objects: Values to use instead of the saved ones (never unpickled).
            print_system_info: Print the saving and the current system's info.
            force_reset: SB3's: reset the env before the next ``learn``.
            trust_pickle: Fall back to SB3's own load, which unpickles the file: only for files
                you trust, e.g. a model saved before dagger-gym wrote pickle-free files.
            **kwargs: Attributes to set on the loaded model (e.g. ``expert=``).

        Returns:
            The new model.

        Raises:
            ModelFileError: For a file the safe load cannot read; the message names the file,
                what it holds and what to do.
        """
        raw, name = read_model_file(path)
        contents = ModelArchive.open(raw, name)
        if contents.description is not None:
            _check_description(contents, cls)
        objects = dict(custom_objects or {})
        if not trust_pickle:
            if contents.description is None:
                raise ModelFileError(name, contents.foreign_message(cls.__name__))
            objects = {**_rebuild_pickled_keys(contents, cls, objects), **objects}
            if not sb3_loads_weights_only():
                contents.check_weights()
        try:
            model = super().load(  # type: ignore[misc]
                io.BytesIO(raw),
                env=env,
                device=device,
                custom_objects=objects,
                print_system_info=print_system_info,
                force_reset=force_reset,
                **kwargs,
            )
        except pickle.UnpicklingError as error:
            contents.check_weights()  # names the entry that holds more than weights
            raise ModelFileError(name, contents.weights_message(error)) from error
        return model  # type: ignore[no-any-return]


def _unsafe_reason(key: str, reason: str) -> str:
    if key == "learning_rate":
        return (
            f"learning_rate: a callable learning_rate cannot be saved pickle-free ({reason}); "
            "use a float, or SB3's ConstantSchedule or LinearSchedule"
        )
    return f"{key}: {reason}"


def _check_description(contents: ModelArchive, cls: type) -> None:
    """Refuse newer file formats and other trainers' models."""
    description, name = contents.description or {}, contents.name
    version = description.get("dagger_gym_version", "?")
    layout = description.get("format")
    if not isinstance(layout, int) or layout > FORMAT_VERSION:
        raise ModelFileError(
            name,
            f"{name} was written by dagger-gym {version} in model-file format {layout!r}; this "
            f"dagger-gym ({__version__}) reads format {FORMAT_VERSION}: upgrade dagger-gym.",
        )
    trainer = description.get("trainer") or {}
    saved = (trainer.get("module"), trainer.get("qualname"))
    if saved == (cls.__module__, cls.__qualname__):
        return
    # dagger-gym's own trainers moved between modules (0.1.0: dagger_gym.trainers.dagger, now
    # dagger_gym.trainers.algorithms.dagger); their names are unique, so the name decides.
    ours = str(saved[0] or "").startswith("dagger_gym.trainers")
    if ours and cls.__module__.startswith("dagger_gym.trainers") and saved[1] == cls.__qualname__:
        return
    # A user's subclass may read its parent's files; dagger-gym's own trainers are each
    # their own algorithm even where one derives from another (AggreVaTe from DAgger).
    user_subclass = not cls.__module__.startswith("dagger_gym.")
    if user_subclass and any((k.__module__, k.__qualname__) == saved for k in cls.__mro__[1:]):
        return
    raise ModelFileError(
        name,
        f"{name} holds a {saved[1]} model (class {saved[0]}.{saved[1]}, saved by dagger-gym "
        f"{version}), not a {cls.__qualname__}: load it with {saved[1]}.load(...) instead of "
        f"{cls.__qualname__}.load(...).",
    )


def _rebuild_pickled_keys(
    contents: ModelArchive, cls: type, custom_objects: dict[str, Any]
) -> dict[str, Any]:
    """The pickle-free value of every key SB3 pickled, for SB3's ``custom_objects``."""
    description = contents.description or {}
    values, unsafe = description.get("values") or {}, description.get("unsafe") or {}
    skipped = set(description.get("reset") or ()) | set(description.get("rebuilt") or ())
    objects: dict[str, Any] = {}
    problems: list[str] = []
    for key in contents.pickled_keys():
        if key in custom_objects:
            continue
        if key in RESET_KEYS and key in skipped:
            objects[key] = None
        elif key in REBUILT_KEYS and key in skipped:
            continue  # after the loop: it needs learning_rate
        elif key in values:
            try:
                objects[key] = decode_value(values[key])
            except UnsafeValueError as error:
                problems.append(f"{key}: {error}")
        elif key in unsafe:
            problems.append(str(unsafe[key]))
        else:
            problems.append(
                f"{key}: the file's pickle-free description has no entry for it (the file was "
                "written by an older dagger-gym, or edited)"
            )
    if problems:
        raise ModelFileError(
            contents.name,
            f"{contents.name} cannot be loaded without unpickling: {'; '.join(problems)}. "
            + _TRUST_HINT.format(cls=cls.__qualname__),
        )
    if "lr_schedule" in contents.pickled_keys() and "lr_schedule" not in custom_objects:
        rate = {**contents.data, **objects, **custom_objects}.get("learning_rate")
        objects["lr_schedule"] = _schedule(rate)
    return objects


def _schedule(learning_rate: Any) -> Any:
    if hasattr(sb3_utils, "FloatSchedule"):
        return sb3_utils.FloatSchedule(learning_rate)
    return sb3_utils.get_schedule_fn(learning_rate)
