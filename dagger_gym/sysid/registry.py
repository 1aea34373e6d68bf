"""The model classes by name, building a trainer's model and env, and argument checks."""

from __future__ import annotations

import copy
import inspect
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from dagger_gym.naming import check_keywords, did_you_mean
from dagger_gym.sysid.controllers import ControlTask
from dagger_gym.sysid.models import DynamicsModel, LinearModel, TimeVaryingLinearModel
from dagger_gym.sysid.neural import NeuralModel

__all__ = ["MODEL_CLASSES", "check_count", "make_model", "single_env"]

MODEL_CLASSES: dict[str, type[DynamicsModel]] = {
    "LinearModel": LinearModel,
    "TimeVaryingLinearModel": TimeVaryingLinearModel,
    "NeuralModel": NeuralModel,
}
"""Model names usable as a trainer's first argument (and as ``policy:`` in a zoo file)."""


def make_model(
    model_class: Any,
    state_dim: int,
    control_dim: int,
    task: ControlTask,
    model_kwargs: dict[str, Any] | None = None,
    seed: int | None = None,
) -> DynamicsModel:
    """The model of a task from a class, a name, an instance (copied) or ``"auto"``.

    ``"auto"`` is :class:`TimeVaryingLinearModel` for a target that moves (the funnel), else
    :class:`LinearModel`. A class that takes ``seed`` gets the trainer's unless given one.

    Raises:
        ValueError: For an unknown name (naming the closest), kwargs with an instance, or an
            instance of other sizes than the env's.
        TypeError: For anything that is not a model, a model class or a name.
    """
    kwargs = dict(model_kwargs or {})
    if isinstance(model_class, DynamicsModel):
        if kwargs:
            raise ValueError("model_kwargs apply to a model class, not to a model instance.")
        if (model_class.state_dim, model_class.control_dim) != (state_dim, control_dim):
            raise ValueError(
                f"the model has state_dim={model_class.state_dim}, control_dim="
                f"{model_class.control_dim}; the env needs {state_dim} and {control_dim}."
            )
        return copy.deepcopy(model_class)
    if isinstance(model_class, str):
        if model_class == "auto":
            model_class = LinearModel if task.stationary else TimeVaryingLinearModel
        elif model_class in MODEL_CLASSES:
            model_class = MODEL_CLASSES[model_class]
        else:
            hint = did_you_mean(model_class, [*MODEL_CLASSES, "auto"])
            raise ValueError(
                f"unknown model class {model_class!r}.{hint} Choose one of "
                f"{['auto', *MODEL_CLASSES]}, a DynamicsModel subclass or an instance."
            )
    if not (isinstance(model_class, type) and issubclass(model_class, DynamicsModel)):
        raise TypeError(
            "model_class must be a DynamicsModel subclass, an instance or a name, got "
            f"{model_class!r}."
        )
    check_keywords(model_class, kwargs, "model_kwargs")
    if "seed" in inspect.signature(model_class).parameters and "seed" not in kwargs:
        kwargs["seed"] = seed
    return model_class.build(state_dim, control_dim, task.horizon, **kwargs)


def check_count(value: Any, name: str, minimum: int = 1) -> int:
    """``value`` as an int, if it is an integer of at least ``minimum`` (else ValueError)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}.")
    return int(value)


def single_env(env: Any, env_kwargs: dict[str, Any]) -> gym.Env[Any, Any]:
    """The one Gymnasium env a trainer runs: made from an id, or the first of a DummyVecEnv."""
    if isinstance(env, str):
        return gym.make(env, **env_kwargs)
    if isinstance(env, DummyVecEnv):  # as dagger_gym.runs.make_run builds it
        return env.envs[0]
    if isinstance(env, VecEnv):
        raise TypeError(
            "system identification runs one env in this process (it restarts episodes with "
            "behaviours that read the env's expert and targets): pass an env id or a gymnasium.Env."
        )
    if not isinstance(env, gym.Env):
        raise TypeError(f"env must be an env id or a gymnasium.Env, got {type(env).__name__}.")
    return env
