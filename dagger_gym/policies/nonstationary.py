"""Forward training's non-stationary policy: one policy per time step (reference §4.1).

Forward training "learns a non-stationary policy by training a different policy for each time
step in sequence, starting from the first step" (§4.1, after Ross and Bagnell [2010]): policy
``t`` is trained on the states reached at step ``t`` by executing policies ``0 .. t-1``. The
time step within the episode is carried in the SB3 ``state``, like a recurrent policy's hidden
state, so :func:`~stable_baselines3.common.evaluation.evaluate_policy` runs it unchanged.

The helpers that act with one component per env (:func:`component_actions`) are shared with
:class:`~dagger_gym.policies.mixture.MixturePolicy`.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

__all__ = ["NonStationaryPolicy", "component_actions"]


def batch_size(obs: PyTorchObs) -> int:
    """Number of rows of a (possibly Dict) observation tensor."""
    if isinstance(obs, dict):
        return int(next(iter(obs.values())).shape[0])
    return int(obs.shape[0])


def as_component(module: nn.Module) -> BasePolicy:
    """A composite's component as the SB3 policy it is built as (an ``nn.ModuleList`` item).

    Raises:
        TypeError: If the module is not an SB3 ``BasePolicy``.
    """
    if not isinstance(module, BasePolicy):
        raise TypeError(
            f"A component must be an SB3 BasePolicy (it acts through _predict), got "
            f"{type(module).__name__}."
        )
    return module


def component_actions(
    components: nn.ModuleList | Sequence[BasePolicy],
    obs: PyTorchObs,
    indices: np.ndarray,
    deterministic: bool,
    action_space: spaces.Space[Any],
) -> np.ndarray:
    """Actions of ``components[indices[i]]`` on row ``i`` of ``obs``; rows with index -1 are 0.

    Each component acts on its own rows as its ``predict`` would (``_predict``, then unscaling
    of squashed Box actions or clipping to the bounds).
    """
    shape = (len(indices), *(action_space.shape or ()))
    parts: list[tuple[np.ndarray, np.ndarray]] = []
    for k in np.unique(indices[indices >= 0]):
        policy = as_component(components[int(k)])
        rows = indices == k
        if rows.all():
            sub = obs
        else:
            mask = torch.as_tensor(rows, device=_device_of(obs))
            sub = {key: v[mask] for key, v in obs.items()} if isinstance(obs, dict) else obs[mask]
        if isinstance(sub, dict):
            sub = {key: v.to(policy.device) for key, v in sub.items()}
        else:
            sub = sub.to(policy.device)
        with torch.no_grad():
            predicted = policy._predict(sub, deterministic=deterministic)
        actions = predicted.cpu().numpy().reshape((-1, *shape[1:]))
        if isinstance(action_space, spaces.Box):
            if policy.squash_output:
                actions = policy.unscale_action(actions)
            else:
                actions = np.clip(actions, action_space.low, action_space.high)
        parts.append((rows, actions))
    dtype = np.result_type(*(a.dtype for _, a in parts)) if parts else action_space.dtype
    out = np.zeros(shape, dtype=dtype)
    for rows, actions in parts:
        out[rows] = actions
    return out


def state_array(state: Any, n: int, what: str) -> np.ndarray | None:
    """The int64 array of an SB3 ``state`` (a 1-tuple or an array), checked to have ``n`` rows."""
    if state is None:
        return None
    array = state[0] if isinstance(state, tuple) else state
    array = np.asarray(array).reshape(-1)
    if array.shape != (n,) or not np.issubdtype(array.dtype, np.integer):
        raise ValueError(
            f"state must hold one integer {what} per env ({n}), got {array.shape} of "
            f"{array.dtype}: pass back the state returned by the previous predict(), or None."
        )
    return array.astype(np.int64)


def episode_starts(episode_start: Any, n: int) -> np.ndarray:
    """``episode_start`` as a boolean array of ``n`` rows (None: no episode starts)."""
    if episode_start is None:
        return np.zeros(n, dtype=bool)
    starts = np.asarray(episode_start, dtype=bool).reshape(-1)
    if starts.shape != (n,):
        raise ValueError(f"episode_start must have one entry per env ({n}), got {starts.shape}.")
    return starts


def _device_of(obs: PyTorchObs) -> torch.device:
    return next(iter(obs.values())).device if isinstance(obs, dict) else obs.device


class NonStationaryPolicy(BasePolicy):
    """``horizon`` component policies; component ``t`` acts at step ``t`` of each episode.

    :meth:`predict` returns the state ``(t,)``, the next time step of each env: pass it back
    with ``episode_start`` (True resets that env to step 0; a None state starts every env at
    step 0). Steps at or past the horizon use the last component, so episodes longer than the
    horizon still run.

    The policy is not trained as a whole (:meth:`imitation_loss` raises): train
    :meth:`component` ``t`` with its own optimizer, :meth:`optimizer_for` ``t``.

    Args:
        observation_space: Observation space of every component.
        action_space: Action space of every component.
        lr_schedule: Learning-rate schedule of the components' optimizers.
        horizon: Number of time steps T, i.e. of components.
        component_class: The SB3 policy class of every component.
        component_kwargs: Constructor arguments of the components besides the spaces and
            ``lr_schedule``.
        steps_per_component: Time steps each component covers: component ``k`` acts at steps
            ``k * steps_per_component`` to ``(k + 1) * steps_per_component - 1``. The
            reference's forward training is ``1`` (one policy per step); larger blocks make long
            horizons affordable (forward training over blocks of time).
    """

    composite: ClassVar[bool] = True
    """Trained one component at a time (:func:`~dagger_gym.policies.is_composite`)."""

    def __init__(
        self,
        observation_space: spaces.Space[Any],
        action_space: spaces.Space[Any],
        lr_schedule: Schedule,
        horizon: int,
        component_class: type[BasePolicy] = ActorCriticPolicy,
        component_kwargs: dict[str, Any] | None = None,
        steps_per_component: int = 1,
    ) -> None:
        super().__init__(observation_space, action_space)
        if steps_per_component < 1:
            raise ValueError(f"steps_per_component must be >= 1, got {steps_per_component}.")
        self.steps_per_component = int(steps_per_component)
        if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
            raise ValueError(
                f"horizon must be a positive integer (the episode length T), got {horizon!r}."
            )
        self.horizon = int(horizon)
        self.component_class = component_class
        self.component_kwargs = copy.deepcopy(component_kwargs or {})
        self.components = nn.ModuleList(
            component_class(
                observation_space, action_space, lr_schedule, **copy.deepcopy(self.component_kwargs)
            )
            for _ in range(self.horizon)
        )

    def component(self, t: int) -> BasePolicy:
        """The policy of time step ``t`` (0-based, ``0 <= t < horizon``)."""
        if not 0 <= t < self.horizon:
            raise IndexError(
                f"Time step {t} is outside [0, {self.horizon}): components are indexed from 0 "
                "to horizon - 1 (predict() uses the last one past the horizon)."
            )
        return as_component(self.components[t])

    def component_index(self, steps: np.ndarray) -> np.ndarray:
        """The component acting at each time step (the last one past the horizon)."""
        return np.minimum(np.asarray(steps) // self.steps_per_component, self.horizon - 1)

    def optimizer_for(self, t: int) -> torch.optim.Optimizer:
        """The optimizer of component ``t`` (SB3 policies build it in their constructor)."""
        optimizer = getattr(self.component(t), "optimizer", None)
        if optimizer is None:
            raise AttributeError(
                f"Component {t} ({self.component_class.__name__}) has no optimizer: use a "
                "component class that builds self.optimizer, as SB3 policies do."
            )
        return optimizer

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Act with component ``t`` in each env, and return the next steps ``(t + 1,)``."""
        self.set_training_mode(False)
        obs, vectorized = self.obs_to_tensor(observation)
        n = batch_size(obs)
        steps = state_array(state, n, "time step")
        steps = np.zeros(n, dtype=np.int64) if steps is None else steps.copy()
        if np.any(steps < 0):
            raise ValueError(f"Time steps in state must be >= 0, got {steps}.")
        steps[episode_starts(episode_start, n)] = 0
        indices = self.component_index(steps)
        actions = component_actions(self.components, obs, indices, deterministic, self.action_space)
        return (actions if vectorized else actions.squeeze(axis=0)), (steps + 1,)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> torch.Tensor:
        """Not defined without the time step: use :meth:`predict` with its state."""
        raise TypeError(
            "A NonStationaryPolicy needs the time step: call predict(obs, state, episode_start), "
            "or component(t)._predict(obs)."
        )

    def imitation_loss(self, *args: Any, **kwargs: Any) -> torch.Tensor:
        """Not defined (nor ``get_distribution``): train :meth:`component` ``t`` instead."""
        raise TypeError(
            "A NonStationaryPolicy is not trained as a whole: train component(t) on the data of "
            "time step t with optimizer_for(t)."
        )

    cost_sensitive_loss = imitation_loss
    get_distribution = imitation_loss

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {
            "observation_space": self.observation_space,
            "action_space": self.action_space,
            "lr_schedule": self._dummy_schedule,
            "horizon": self.horizon,
            "component_class": self.component_class,
            "component_kwargs": copy.deepcopy(self.component_kwargs),
            "steps_per_component": self.steps_per_component,
        }
