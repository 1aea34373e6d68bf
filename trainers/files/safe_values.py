"""A pickle-free JSON form of the values an SB3 model zip otherwise cloudpickles.

SB3 (``save_util.data_to_json``) cloudpickles every attribute that is not plain JSON: spaces,
schedules, random generators, deques, numpy values, and the classes in ``policy_class`` and
``policy_kwargs``. :func:`encode_value` writes such a value as JSON with tagged objects
(``{":space:": ...}``, ``{":class:": "module:qualname"}``, ...); :func:`decode_value` rebuilds it
without unpickling anything. Classes are written as import paths and, on reading, imported only
from an allow-list of modules (:data:`ALLOWED_CLASS_MODULES`) and only if the object found is a
class of the kind that module may provide (a policy, a feature extractor, an activation module,
an optimizer). Online learners given as objects (``learner=ConvexFTL(max_iter=50)``) are
written as their class and constructor arguments, read back from the attributes of the same
names, and rebuilt by calling the constructor (:data:`ALLOWED_OBJECT_MODULES`). Anything else
cannot be described: :class:`UnsafeValueError` says why.
"""

from __future__ import annotations

import collections
import importlib
import inspect
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common import utils as sb3_utils
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from dagger_gym.learners import OnlineLearner

__all__ = [
    "ALLOWED_CLASS_MODULES",
    "ALLOWED_OBJECT_MODULES",
    "UnsafeValueError",
    "decode_value",
    "encode_value",
    "resolve_class",
]

ALLOWED_CLASS_MODULES: tuple[tuple[str, tuple[type, ...]], ...] = (
    ("stable_baselines3", (BasePolicy, BaseFeaturesExtractor)),
    ("dagger_gym.policies", (BasePolicy, BaseFeaturesExtractor)),
    ("torch.nn.modules.activation", (torch.nn.Module,)),
    ("torch.optim", (torch.optim.Optimizer,)),
)
"""Module prefixes a model file may name classes from, with the base each class must have."""

ALLOWED_OBJECT_MODULES: tuple[tuple[str, tuple[type, ...]], ...] = (
    ("dagger_gym.learners", (OnlineLearner,)),
)
"""Classes whose instances a model file may hold, rebuilt by calling their constructor."""

_ALLOWED_WORDS = (
    "SB3 policies and feature extractors, dagger_gym.policies, torch.nn activation modules and "
    "torch.optim optimizers"
)
_BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")
_NUMERIC_KINDS = "biuf"
_SPACE_TYPES: dict[str, type[gym.Space[Any]]] = {
    "Discrete": gym.spaces.Discrete,
    "Box": gym.spaces.Box,
    "MultiDiscrete": gym.spaces.MultiDiscrete,
    "MultiBinary": gym.spaces.MultiBinary,
    "Dict": gym.spaces.Dict,
    "Tuple": gym.spaces.Tuple,
}
# SB3 >= 2.6 keeps schedules as small classes; older versions use closures (not describable).
_SCHEDULES: dict[str, tuple[str, ...]] = {
    "ConstantSchedule": ("val",),
    "LinearSchedule": ("start", "end", "end_fraction"),
    "FloatSchedule": ("value_schedule",),
}


class UnsafeValueError(ValueError):
    """A value that has no pickle-free form, or a stored form that may not be rebuilt."""


# ---------------------------------------------------------------------------------- encoding
def encode_value(value: Any) -> Any:
    """The JSON form of ``value`` (see the module docstring for what can be written).

    Raises:
        UnsafeValueError: For a value that can only be pickled (a function, an arbitrary
            object, a class outside :data:`ALLOWED_CLASS_MODULES`).
    """
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, np.generic):
        return _encode_numpy(value)
    if isinstance(value, int | float):
        return value
    if isinstance(value, np.ndarray):
        return _encode_numpy(value)
    if isinstance(value, list):
        return [encode_value(item) for item in value]
    if isinstance(value, tuple):
        return {":tuple:": [encode_value(item) for item in value]}
    if isinstance(value, dict):
        return _encode_dict(value)
    if isinstance(value, collections.deque):
        return {":deque:": [encode_value(item) for item in value], "maxlen": value.maxlen}
    if isinstance(value, type):
        return {":class:": _class_path(value)}
    if isinstance(value, gym.Space):
        return {":space:": _encode_space(value)}
    if isinstance(value, np.random.Generator):
        return {":generator:": _encode_generator(value)}
    object_bases = _allowed_bases(type(value).__module__, ALLOWED_OBJECT_MODULES)
    if object_bases and isinstance(value, object_bases):
        return _encode_object(value)
    name = type(value).__name__
    if name in _SCHEDULES and getattr(sb3_utils, name, None) is type(value):
        fields = {field: encode_value(getattr(value, field)) for field in _SCHEDULES[name]}
        return {":schedule:": name, **fields}
    if callable(value) and hasattr(value, "__qualname__"):
        what = f"a function ({getattr(value, '__module__', '?')}.{value.__qualname__})"
    else:
        what = (
            f"{'a callable' if callable(value) else 'an object'} of type {type(value).__qualname__}"
        )
    raise UnsafeValueError(f"it holds {what}, which can only be saved by pickling it")


def _encode_numpy(value: np.ndarray | np.generic) -> dict[str, Any]:
    if value.dtype.kind not in _NUMERIC_KINDS:
        raise UnsafeValueError(f"it holds a numpy value of dtype {value.dtype}, not a number")
    if isinstance(value, np.generic):
        return {":scalar:": value.item(), "dtype": value.dtype.str}
    return {":ndarray:": value.tolist(), "dtype": value.dtype.str, "shape": list(value.shape)}


def _encode_dict(value: dict[Any, Any]) -> dict[str, Any]:
    if not all(isinstance(key, str) for key in value):
        raise UnsafeValueError(f"it holds a dict with keys that are not strings: {list(value)}")
    encoded = {key: encode_value(item) for key, item in value.items()}
    # Tags start with ":"; a plain dict whose keys do too is wrapped so it cannot pass for one.
    if any(key.startswith(":") for key in value):
        return {":dict:": encoded}
    return encoded


def _encode_object(value: Any) -> dict[str, Any]:
    """An allow-listed object as its class and the constructor arguments that rebuild it."""
    cls = type(value)
    arguments = {}
    for parameter in list(inspect.signature(cls.__init__).parameters.values())[1:]:
        if parameter.kind in (parameter.VAR_POSITIONAL, parameter.VAR_KEYWORD) or (
            parameter.name not in vars(value)
        ):
            raise UnsafeValueError(
                f"it holds a {cls.__qualname__} whose constructor argument {parameter.name!r} is "
                "not kept as an attribute of that name, so it cannot be rebuilt without pickle"
            )
        arguments[parameter.name] = encode_value(vars(value)[parameter.name])
    return {":object:": f"{cls.__module__}:{cls.__qualname__}", "arguments": arguments}


def _class_path(cls: type) -> str:
    path = f"{cls.__module__}:{cls.__qualname__}"
    if _allowed_bases(cls.__module__, ALLOWED_CLASS_MODULES) is None or "<" in cls.__qualname__:
        raise UnsafeValueError(
            f"it names the class {path}, which is not on the allow-list of classes a model file "
            f"may name ({_ALLOWED_WORDS})"
        )
    return path


def _encode_space(space: gym.Space[Any]) -> dict[str, Any]:
    kind = type(space).__name__
    if _SPACE_TYPES.get(kind) is not type(space):
        raise UnsafeValueError(
            f"it holds a {type(space).__module__}.{type(space).__qualname__} space; only "
            f"{', '.join(_SPACE_TYPES)} spaces (nested) are saved without pickle"
        )
    if isinstance(space, gym.spaces.Dict):
        return {"type": kind, "spaces": [[k, _encode_space(s)] for k, s in space.spaces.items()]}
    if isinstance(space, gym.spaces.Tuple):
        return {"type": kind, "spaces": [_encode_space(s) for s in space.spaces]}
    if isinstance(space, gym.spaces.Discrete):
        return {"type": kind, "n": int(space.n), "start": int(space.start), "dtype": _dtype(space)}
    if isinstance(space, gym.spaces.Box):
        low, high = (_compact(bound) for bound in (space.low, space.high))
        return {"type": kind, "low": low, "high": high, "shape": list(space.shape)} | {
            "dtype": _dtype(space)
        }
    if isinstance(space, gym.spaces.MultiDiscrete):
        return {"type": kind, "nvec": space.nvec.tolist(), "start": space.start.tolist()} | {
            "dtype": _dtype(space)
        }
    n = space.n  # MultiBinary
    return {"type": kind, "n": int(n) if isinstance(n, int | np.integer) else list(n)}


def _dtype(space: gym.Space[Any]) -> str:
    return np.dtype(space.dtype).str


def _compact(bound: np.ndarray) -> Any:
    """A Box bound as one number when all its entries are equal (image spaces), else a list."""
    flat = bound.reshape(-1)
    if flat.size and np.all(flat == flat[0]):
        return flat[0].item()
    return bound.tolist()


def _encode_generator(rng: np.random.Generator) -> dict[str, Any]:
    state = rng.bit_generator.state
    if state.get("bit_generator") not in _BIT_GENERATORS:
        raise UnsafeValueError(f"it holds a generator of {state.get('bit_generator')!r}")
    return {"bit_generator": state["bit_generator"], "state": encode_value(state)}


# ---------------------------------------------------------------------------------- decoding
def decode_value(data: Any) -> Any:
    """Rebuild a value written by :func:`encode_value`; nothing is unpickled or evaluated.

    Raises:
        UnsafeValueError: For a class outside the allow-list, or a malformed description.
    """
    if isinstance(data, list):
        return [decode_value(item) for item in data]
    if not isinstance(data, dict):
        if data is not None and not isinstance(data, bool | int | float | str):
            raise UnsafeValueError(f"unexpected JSON value {data!r:.80}")
        return data
    tags = [key for key in data if key.startswith(":")]
    if not tags:
        return {key: decode_value(item) for key, item in data.items()}
    try:
        return _decode_tagged(tags[0], data)
    except UnsafeValueError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, OverflowError) as error:
        raise UnsafeValueError(f"a malformed {tags[0]} entry ({error!r})") from error


def _decode_tagged(tag: str, data: dict[str, Any]) -> Any:
    if tag == ":dict:":
        return {key: decode_value(item) for key, item in data[tag].items()}
    if tag == ":tuple:":
        return tuple(decode_value(item) for item in data[tag])
    if tag in (":scalar:", ":ndarray:"):
        dtype = np.dtype(data["dtype"])
        if dtype.kind not in _NUMERIC_KINDS:
            raise UnsafeValueError(f"a numpy value of dtype {dtype}, not a number")
        if tag == ":scalar:":
            return dtype.type(data[tag])
        return np.asarray(data[tag], dtype=dtype).reshape(data["shape"])
    if tag == ":deque:":
        return collections.deque((decode_value(i) for i in data[tag]), maxlen=data["maxlen"])
    if tag == ":class:":
        return resolve_class(data[tag])
    if tag == ":object:":
        cls = resolve_class(data[tag], ALLOWED_OBJECT_MODULES)
        return cls(**decode_value(data["arguments"]))
    if tag == ":space:":
        return _decode_space(data[tag])
    if tag == ":generator:":
        return _decode_generator(data[tag])
    if tag == ":schedule:" and data[tag] in _SCHEDULES:
        schedule = getattr(sb3_utils, data[tag], None)
        if schedule is None:
            raise UnsafeValueError(f"a {data[tag]}, which this SB3 version does not have")
        return schedule(*(decode_value(data[field]) for field in _SCHEDULES[data[tag]]))
    raise UnsafeValueError(f"an unknown entry {tag!r}")


def _allowed_bases(
    module: str, table: tuple[tuple[str, tuple[type, ...]], ...]
) -> tuple[type, ...] | None:
    for prefix, bases in table:
        if module == prefix or module.startswith(prefix + "."):
            return bases
    return None


def resolve_class(
    path: str, table: tuple[tuple[str, tuple[type, ...]], ...] = ALLOWED_CLASS_MODULES
) -> type:
    """Import the class ``"module:qualname"``, only from the allow-list ``table``.

    The module is checked before it is imported, and the object found must be a class defined
    there under that name (not an alias such as ``module:th.load``) with the required base.

    Raises:
        UnsafeValueError: For anything else.
    """
    module_name, _, qualname = str(path).partition(":")
    bases = _allowed_bases(module_name, table)
    refused = UnsafeValueError(
        f"it names {path!r}, which is not on the allow-list of classes a model file may name "
        f"({_ALLOWED_WORDS})"
    )
    if bases is None or not qualname or "<" in qualname:
        raise refused
    try:
        found: Any = importlib.import_module(module_name)
        for part in qualname.split("."):
            found = getattr(found, part)
    except (ImportError, AttributeError) as error:
        raise UnsafeValueError(f"it names {path!r}, which cannot be imported ({error})") from error
    if not (
        isinstance(found, type)
        and found.__module__ == module_name
        and found.__qualname__ == qualname
        and issubclass(found, bases)
    ):
        raise refused
    return found


def _decode_space(data: dict[str, Any]) -> gym.Space[Any]:
    kind = data["type"]
    if kind == "Dict":
        return gym.spaces.Dict({str(k): _decode_space(s) for k, s in data["spaces"]})
    if kind == "Tuple":
        return gym.spaces.Tuple([_decode_space(s) for s in data["spaces"]])
    if kind == "MultiBinary":
        return gym.spaces.MultiBinary(data["n"])
    dtype = np.dtype(data["dtype"])
    if dtype.kind not in _NUMERIC_KINDS:
        raise UnsafeValueError(f"a {kind} space of dtype {dtype}")
    # Older Gymnasium 1.x has no dtype argument for Discrete: pass it only when not the default.
    dtype_kwargs: dict[str, Any] = {} if dtype == np.int64 else {"dtype": dtype}
    if kind == "Discrete":
        return gym.spaces.Discrete(int(data["n"]), start=int(data["start"]), **dtype_kwargs)
    if kind == "Box":
        shape = tuple(int(n) for n in data["shape"])
        low, high = (
            np.broadcast_to(np.asarray(data[b], dtype), shape).copy() for b in ("low", "high")
        )
        return gym.spaces.Box(low=low, high=high, shape=shape, dtype=dtype)  # type: ignore[arg-type]
    if kind == "MultiDiscrete":
        return gym.spaces.MultiDiscrete(data["nvec"], start=data["start"], **dtype_kwargs)
    raise UnsafeValueError(f"a space of type {kind!r}")


def _decode_generator(data: dict[str, Any]) -> np.random.Generator:
    name = data["bit_generator"]
    if name not in _BIT_GENERATORS:
        raise UnsafeValueError(f"a random generator of {name!r}")
    bit_generator = getattr(np.random, name)()
    bit_generator.state = decode_value(data["state"])
    return np.random.Generator(bit_generator)
