"""A lean deterministic ``predict`` for collection and evaluation: the network's forward only.

SB3's ``BasePolicy.predict`` costs about 0.3 ms a call on CartPole's MLP, several times the
network's own forward: each call walks the whole module tree to switch it to evaluation mode
(``train(False)`` sets an attribute on every submodule), copies and checks the observation,
builds a ``torch.distributions.Categorical`` (validating its arguments) to take its mode, and
reshapes. Collection and evaluation call it once per vectorised env step, so with one env per
episode it is most of an evaluation's time.

:class:`LeanPredictor` gives the same actions as ``policy.predict(obs, deterministic=True)``
without that work, under ``torch.inference_mode``:

- an SB3 ``ActorCriticPolicy`` (``MlpPolicy``, ``CnnPolicy``, ``MultiInputPolicy``) with a
  ``Categorical`` or diagonal Gaussian action distribution and none of the methods on the path
  overridden: the features extractor, the actor's MLP and the action net, then the mode
  (the argmax of the probabilities, computed as the distribution computes them, so that even
  ties between logits resolve as ``predict`` resolves them; the mean for Gaussians);
- any other SB3 policy that keeps ``BasePolicy.predict`` (``LinearPolicy``, SB3's other
  policies): its own ``_predict``, with the observation converted once.

It checks only what decides that the fast path gives ``predict``'s answer: every observation
(or every key of a Dict one) is a numpy array of shape ``(n, *space.shape)``, and the modules
are in evaluation mode (a policy left in training mode is switched, as ``predict`` does). Anything
else (an unbatched observation, a list, channel-last images for a channel-first space) goes to
``policy.predict``, as do composite policies (mixtures draw their component), recurrent ones and
stochastic actions. Box actions are clipped to the bounds (or unscaled for a squashing policy),
exactly as ``predict`` does.

A predictor is kept per policy object (:func:`lean_predictor`), holding the policy weakly. It
reads the policy's submodules and device at every call, so that new weights (loaded in place) or
a move to another device are seen at once; the modules whose mode it checks are those the policy
had when the predictor was built.
"""

from __future__ import annotations

import math
import weakref
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.distributions import (
    CategoricalDistribution,
    DiagGaussianDistribution,
)
from stable_baselines3.common.policies import ActorCriticPolicy, BaseModel, BasePolicy
from torch import nn

from dagger_gym.policies.protocol import is_composite

__all__ = ["LeanPredictor", "lean_predictor", "predict_actions"]

TIE_TOLERANCE = 1e-5
"""Logits closer than this (relative to their size, at least 1) take the distribution's path."""
_SMALL_BATCH = 16
"""Logit arrays up to this size are checked with Python floats, larger ones with numpy."""

_ACTOR_CRITIC_PATH = ("predict", "_predict", "get_distribution", "_get_action_dist_from_latent")
"""The ``ActorCriticPolicy`` methods whose work the direct forward replaces."""


def _keeps(policy: BasePolicy, owner: type, names: tuple[str, ...]) -> bool:
    """Whether ``type(policy)`` inherits ``names`` from ``owner`` unchanged."""
    return all(getattr(type(policy), name) is getattr(owner, name) for name in names)


def _leaf_fits(value: Any, space: spaces.Space[Any]) -> bool:
    """A batch of observations of ``space`` that ``obs_to_tensor`` would pass through as is."""
    return (
        isinstance(value, np.ndarray)
        and value.ndim == len(space.shape or ()) + 1
        and value.shape[1:] == space.shape
    )


def _tensor(array: np.ndarray, device: torch.device) -> torch.Tensor:
    """The array as a tensor on ``device``, sharing its memory where it can (CPU, writeable).

    ``predict`` copies it first (``np.array``); here it is only read, under inference mode.
    """
    if not array.flags.writeable or not array.flags.c_contiguous:
        array = np.array(array)
    tensor = torch.from_numpy(array)
    return tensor if device.type == "cpu" else tensor.to(device)


class LeanPredictor:
    """``policy.predict(obs, deterministic=True)[0]`` without its per-call work.

    Build it with :func:`lean_predictor`, which returns None for policies it does not apply to.

    Args:
        policy: An SB3 policy that keeps ``BasePolicy.predict``.
    """

    def __init__(self, policy: BasePolicy) -> None:
        self._policy = weakref.ref(policy)
        observation_space, action_space = policy.observation_space, policy.action_space
        self._observation_space = observation_space
        self._keys = (
            dict(observation_space.spaces) if isinstance(observation_space, spaces.Dict) else None
        )
        """A Dict space's keys and spaces (None for other spaces)."""
        self._action_shape = (-1, *(action_space.shape or ()))
        self._bounds = (
            (action_space.low, action_space.high) if isinstance(action_space, spaces.Box) else None
        )
        """A Box action space's bounds, which predict clips to (None for other spaces)."""
        self._squash = bool(getattr(policy, "squash_output", False))
        # The submodules, whose mode predict() would set; the root is read through the weak
        # reference (a strong one here would keep the policy alive in the cache).
        self._submodules = [module for module in policy.modules() if module is not policy]
        self._parameter = next(iter(policy.parameters()), None)
        self.mode = "_predict"
        """How actions are computed: ``"argmax"`` (logits), ``"mean"`` (Gaussian) or
        ``"_predict"`` (the policy's own, with ``predict``'s conversions skipped)."""
        if isinstance(policy, ActorCriticPolicy) and _keeps(
            policy, ActorCriticPolicy, _ACTOR_CRITIC_PATH
        ):
            distribution = type(policy.action_dist)
            if distribution is CategoricalDistribution:
                self.mode = "argmax"
            elif distribution is DiagGaussianDistribution:
                self.mode = "mean"

    def __call__(self, observation: Any) -> np.ndarray:
        """The actions ``policy.predict(observation, deterministic=True)`` returns."""
        policy = self._policy()
        if policy is None:
            raise ReferenceError("The policy of this LeanPredictor no longer exists.")
        if not self._fits(observation):
            return np.asarray(policy.predict(observation, deterministic=True)[0])
        if policy.training or any(module.training for module in self._submodules):
            policy.set_training_mode(False)
        device = self._parameter.device if self._parameter is not None else torch.device("cpu")
        with torch.inference_mode():
            actions = self._actions(policy, self._as_tensor(observation, device))
        if actions is None:  # non-finite logits: predict's distribution says what it makes of them
            return np.asarray(policy.predict(observation, deterministic=True)[0])
        actions = actions.reshape(self._action_shape)
        if self._bounds is None:
            return actions
        if self._squash:
            return np.asarray(policy.unscale_action(actions))
        return np.clip(actions, *self._bounds)

    def _fits(self, observation: Any) -> bool:
        if self._keys is None:
            return _leaf_fits(observation, self._observation_space)
        return (
            isinstance(observation, dict)
            and observation.keys() == self._keys.keys()
            and all(_leaf_fits(observation[key], space) for key, space in self._keys.items())
        )

    def _as_tensor(self, observation: Any, device: torch.device) -> Any:
        if self._keys is not None:
            return {key: _tensor(value, device) for key, value in observation.items()}
        return _tensor(observation, device)

    def _actions(self, policy: Any, obs: Any) -> np.ndarray | None:
        if self.mode == "_predict":
            return policy._predict(obs, deterministic=True).cpu().numpy()
        # ActorCriticPolicy.get_distribution, then the distribution's mode.
        features = BaseModel.extract_features(policy, obs, policy.pi_features_extractor)
        scores = policy.action_net(policy.mlp_extractor.forward_actor(features))
        if self.mode == "mean":
            return scores.cpu().numpy()
        logits = scores.cpu().numpy()
        if logits.shape[1] > 1 and not _clear_modes(logits):
            if not np.isfinite(logits).all():
                return None
            # Categorical(logits=...) normalises the logits and takes their softmax; its mode is
            # the argmax of those probabilities, where two logits this close may round to one
            # probability and tie (the first wins). Computed the same way here.
            normalised = scores - scores.logsumexp(dim=-1, keepdim=True)
            return torch.softmax(normalised, dim=-1).argmax(dim=1).cpu().numpy()
        return logits.argmax(axis=1)


def _clear_modes(logits: np.ndarray) -> bool:
    """Whether each row's largest logit is finite and ahead of the next by the tolerance.

    The argmax of such a row is the argmax of its probabilities. Normalised as the distribution
    normalises them (``x - logsumexp(x)``), the two largest logits lie within ``log k`` of 0,
    where float32 steps are about ``1e-6`` or less for up to thousands of actions, and the
    softmax keeps two values a few steps apart in order. :data:`TIE_TOLERANCE` times
    ``max(1, |x|)`` is ten times that and more. NaN and infinite logits fail every comparison,
    so they are never clear.
    """
    if logits.size > _SMALL_BATCH:
        top_two = np.sort(logits, axis=1)[:, -2:]
        gap = top_two[:, 1] - top_two[:, 0]
        clear = gap > TIE_TOLERANCE * np.maximum(1.0, np.abs(top_two[:, 1]))
        return bool(clear.all()) and bool(np.isfinite(logits).all())
    # A VecEnv's batch of a few rows: plain floats cost less than numpy's calls.
    for row in logits.tolist():
        if not all(map(math.isfinite, row)):
            return False
        *_, second, first = sorted(row)
        if not first - second > TIE_TOLERANCE * max(1.0, abs(first)):
            return False
    return True


_PREDICTORS: weakref.WeakKeyDictionary[nn.Module, LeanPredictor] = weakref.WeakKeyDictionary()
_NO_PREDICTOR: weakref.WeakSet[nn.Module] = weakref.WeakSet()


def lean_predictor(policy: Any) -> LeanPredictor | None:
    """The lean deterministic predictor of ``policy``, or None where ``predict`` must run.

    None for anything that is not an SB3 ``BasePolicy`` keeping ``BasePolicy.predict``: composite
    policies (mixtures, one policy per step), recurrent policies, controllers with a ``predict``
    of their own. The predictor is built once per policy object and kept while the policy lives.

    Args:
        policy: The policy that acts.

    Returns:
        Its predictor, or None.
    """
    if not isinstance(policy, BasePolicy) or "predict" in vars(policy):
        return None  # (a predict set on the instance, a wrapper say, is that policy's predict)
    predictor = _PREDICTORS.get(policy)
    if predictor is not None:
        return predictor
    if policy in _NO_PREDICTOR:
        return None
    if is_composite(policy) or not _keeps(policy, BasePolicy, ("predict",)):
        _NO_PREDICTOR.add(policy)
        return None
    predictor = _PREDICTORS[policy] = LeanPredictor(policy)
    return predictor


def predict_actions(policy: Any, observation: Any, deterministic: bool = True) -> np.ndarray:
    """``policy.predict(observation, deterministic=deterministic)[0]``, lean where it can be.

    Deterministic actions of the policies :func:`lean_predictor` takes go through the lean
    path; everything else (stochastic actions, other policies) through ``predict``.

    Args:
        policy: The policy that acts.
        observation: A batch of observations (a VecEnv's).
        deterministic: Whether the policy acts with its deterministic action.

    Returns:
        The actions, as ``predict`` returns them.
    """
    predictor = lean_predictor(policy) if deterministic else None
    if predictor is None:
        return np.asarray(policy.predict(observation, deterministic=deterministic)[0])
    return predictor(observation)
