"""An ensemble of SB3 actor-critic policies: the learner of robot-gated DAgger.

ThriftyDAgger (Hoque et al., CoRL 2021) and EnsembleDAgger (Menda et al., 2019) train K policies
on the same aggregated data and hand control to the expert where they disagree: the ensemble's
*disagreement* (the variance of its members' actions) is their novelty signal. Each member is
trained on its own bootstrap resample of the data; :func:`bootstrap_weights` and
:class:`BootstrapTable` give the online bootstrap of Oza & Russell (2001), a Poisson(1) weight
per member and sample, which :meth:`EnsemblePolicy.bootstrap_loss` applies.

The members act on every step of a collection, so :meth:`EnsemblePolicy.member_scores`
computes all K members' action-net outputs in one batched forward pass: their parameters are
stacked (``torch.func.stack_module_state``) and one actor path is mapped over them
(``torch.func.vmap`` of ``torch.func.functional_call``). The stacked copy is cached and rebuilt
when the members' weights change (see :meth:`EnsemblePolicy.member_scores`); a plain loop over
the members (:meth:`EnsemblePolicy.member_scores_loop`) is used where ``vmap`` fails.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Callable
from typing import Any, cast

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.distributions import (
    BernoulliDistribution,
    CategoricalDistribution,
    DiagGaussianDistribution,
)
from stable_baselines3.common.policies import ActorCriticPolicy, BaseModel, BasePolicy
from stable_baselines3.common.preprocessing import preprocess_obs
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from dagger_gym.policies.bootstrap import BootstrapTable, bootstrap_weights
from dagger_gym.policies.stacked import StackCache, stacked_scores, watch_optimizer_steps

__all__ = ["BootstrapTable", "EnsemblePolicy", "bootstrap_weights"]

_ACTION_SPACES = (spaces.Discrete, spaces.Box, spaces.MultiBinary)
_DISTRIBUTIONS: dict[type[spaces.Space[Any]], type[Any]] = {
    spaces.Discrete: CategoricalDistribution,
    spaces.Box: DiagGaussianDistribution,
    spaces.MultiBinary: BernoulliDistribution,
}
"""The members' action distribution each supported action space must give."""


def _drop_cache_hook(module: nn.Module, incompatible_keys: Any) -> None:
    """A load-state-dict post hook: loaded weights (``assign=True`` too) invalidate the cache."""
    if isinstance(module, EnsemblePolicy):
        module.invalidate_cache()


def _check_member_class(member_class: Any) -> None:
    if isinstance(member_class, type) and issubclass(member_class, ActorCriticPolicy):
        return
    hint = (
        f" (the name {member_class!r} is an SB3 algorithm's alias: pass the class itself)"
        if isinstance(member_class, str)
        else ""
    )
    raise ValueError(
        f"member_class must be an SB3 ActorCriticPolicy subclass, got {member_class!r}{hint}: "
        "pass member_class=ActorCriticPolicy (MlpPolicy), MultiInputActorCriticPolicy "
        "(MultiInputPolicy, for Dict observations) or ActorCriticCnnPolicy (CnnPolicy) from "
        "stable_baselines3.common.policies."
    )


class EnsemblePolicy(BasePolicy):
    """K SB3 actor-critic policies acting as one, with their disagreement as novelty signal.

    The ensemble's action (:meth:`_predict`, deterministic) pools the members: the mean of
    their Gaussian means (Box; ``predict`` then clips to the bounds), the argmax of their mean
    softmax probabilities (Discrete), or their mean Bernoulli probabilities above one half
    (MultiBinary). A stochastic action samples from one member drawn uniformly for the call.

    Training: one optimizer over all members' parameters (:attr:`optimizer`). The default
    learner's loss is :meth:`imitation_loss`, the mean of the members' negative
    log-likelihoods (every member sees every sample); bootstrap training weighs each member's
    loss with its own Poisson(1) weights (:meth:`bootstrap_loss`, :class:`BootstrapTable`).

    Saving: ``_get_constructor_parameters()`` holds ``member_class``, ``n_members``,
    ``member_kwargs`` and ``seed``, and the members are submodules, so SB3's ``state_dict``
    snapshots and model saves carry them. A policy rebuilt from the parameters gets SB3's dummy
    (zero) learning-rate schedule, as SB3's own loads do.

    Args:
        observation_space: Observation space of every member.
        action_space: Action space of every member: Discrete, Box or MultiBinary.
        lr_schedule: Learning-rate schedule (the optimizer's rate is ``lr_schedule(1)``).
        member_class: An SB3 ``ActorCriticPolicy`` subclass (``MlpPolicy``,
            ``MultiInputPolicy``, ``CnnPolicy``).
        n_members: Number of members K (at least 2).
        member_kwargs: The members' other constructor arguments (``net_arch``, ...). Their
            ``optimizer_class`` and ``optimizer_kwargs`` build the ensemble's one optimizer.
        seed: Member k is built under ``torch.manual_seed(seed + k)`` (the global generator is
            restored afterwards); None: built from the global generator, one after another.

    Raises:
        ValueError: For a ``member_class`` that is not an actor-critic policy class, fewer
            than two members, another action space, or members whose action distribution is
            not the plain one of their space (``use_sde``).
    """

    members: nn.ModuleList
    """The K member policies."""

    def __init__(
        self,
        observation_space: spaces.Space[Any],
        action_space: spaces.Space[Any],
        lr_schedule: Schedule,
        member_class: type[ActorCriticPolicy] = ActorCriticPolicy,
        n_members: int = 5,
        member_kwargs: dict[str, Any] | None = None,
        seed: int | None = None,
    ) -> None:
        _check_member_class(member_class)
        if isinstance(n_members, bool) or not isinstance(n_members, int | np.integer):
            raise ValueError(f"n_members must be an integer of at least 2, got {n_members!r}.")
        if n_members < 2:
            raise ValueError(
                f"n_members must be at least 2 (disagreement needs two members), got "
                f"{n_members}: pass n_members=2 or more, or train a single policy instead."
            )
        if not isinstance(action_space, _ACTION_SPACES):
            raise ValueError(
                f"EnsemblePolicy supports Discrete, Box and MultiBinary action spaces, got "
                f"{action_space}: wrap the environment so that its actions are one of these."
            )
        kwargs = copy.deepcopy(member_kwargs or {})
        super().__init__(
            observation_space,
            action_space,
            normalize_images=bool(kwargs.get("normalize_images", True)),
        )
        self._cache = StackCache()
        self.member_class = member_class
        self.n_members = int(n_members)
        self.member_kwargs = copy.deepcopy(kwargs)
        self.seed = seed
        self.members = nn.ModuleList(
            self._build_member(lr_schedule, k) for k in range(self.n_members)
        )
        self._check_members()
        first = self.member_list()[0]
        self.optimizer_class = first.optimizer_class
        self.optimizer_kwargs = first.optimizer_kwargs
        # As ActorCriticPolicy._build: the optimizer with the schedule's initial rate.
        make_optimizer: Callable[..., torch.optim.Optimizer] = self.optimizer_class
        self.optimizer = make_optimizer(
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )
        self.register_load_state_dict_post_hook(_drop_cache_hook)
        watch_optimizer_steps()

    def _build_member(self, lr_schedule: Schedule, k: int) -> ActorCriticPolicy:
        kwargs = copy.deepcopy(self.member_kwargs)
        if self.seed is None:
            return self.member_class(
                self.observation_space, self.action_space, lr_schedule, **kwargs
            )
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(self.seed) + k)
            return self.member_class(
                self.observation_space, self.action_space, lr_schedule, **kwargs
            )

    def member_list(self) -> list[ActorCriticPolicy]:
        """The members, typed (``members`` is an ``nn.ModuleList``)."""
        return cast("list[ActorCriticPolicy]", list(self.members))

    def _check_members(self) -> None:
        first = self.member_list()[0]
        if isinstance(self.observation_space, spaces.Dict) and isinstance(
            first.pi_features_extractor, FlattenExtractor
        ):
            raise ValueError(
                "Dict observations need a features extractor per key: pass member_class="
                "MultiInputActorCriticPolicy (SB3's MultiInputPolicy) from "
                "stable_baselines3.common.policies."
            )
        expected = next(d for s, d in _DISTRIBUTIONS.items() if isinstance(self.action_space, s))
        if type(first.action_dist) is not expected:
            raise ValueError(
                f"The members' action distribution is {type(first.action_dist).__name__}, not "
                f"the {expected.__name__} of a {type(self.action_space).__name__} space: drop "
                "use_sde (and any custom distribution) from member_kwargs."
            )

    # ------------------------------------------------------------------ SB3 interface
    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        # The members preprocess with their own normalize_images, which member_kwargs holds.
        data.pop("normalize_images", None)
        data.update(
            lr_schedule=self._dummy_schedule,
            member_class=self.member_class,
            n_members=self.n_members,
            member_kwargs=copy.deepcopy(self.member_kwargs),
            seed=self.seed,
        )
        return data

    def __getstate__(self) -> dict[str, Any]:
        # The stacked copy and the meta actor are rebuilt on use, not pickled or deep-copied.
        state = dict(super().__getstate__())
        state["_cache"] = StackCache()
        return state

    def train(self, mode: bool = True) -> EnsemblePolicy:
        """Set the training mode; leaving training mode drops the stacked weights.

        ``predict`` calls ``train(False)`` at every call: only the switch from training to
        evaluation (as learners do after their gradient steps) drops the cache.
        """
        if self.training and not mode:
            self.invalidate_cache()
        return super().train(mode)

    def _apply(self, *args: Any, **kwargs: Any) -> Any:
        # .to(), .cuda(), .float() ...: the stacked copy would be on the old device or dtype.
        self.invalidate_cache()
        return super()._apply(*args, **kwargs)

    def forward(self, obs: PyTorchObs, deterministic: bool = False) -> torch.Tensor:
        """The ensemble's action (:meth:`_predict`)."""
        return self._predict(obs, deterministic=deterministic)

    # ------------------------------------------------------------------ member scores
    def invalidate_cache(self) -> None:
        """Drop the members' stacked weights (rebuilt at the next :meth:`member_scores`).

        Needed only after changes the automatic checks miss: a member's parameters replaced
        by new tensors without a load (``member.weight = nn.Parameter(...)``), for example.
        """
        self._cache.stacked = None

    def _member_scores_vmap(self, obs: PyTorchObs) -> torch.Tensor:
        first = self.member_list()[0]
        preprocessed = preprocess_obs(
            obs, self.observation_space, normalize_images=first.normalize_images
        )
        return stacked_scores(self.member_list(), self._cache, preprocessed)

    def member_scores(self, obs: PyTorchObs) -> torch.Tensor:
        """Every member's action-net output, in one batched forward pass over the members.

        The outputs are the logits (Discrete, MultiBinary) or the Gaussian means (Box) of
        ``get_distribution``: SB3's preprocessing (``preprocess_obs``), the actor's features
        extractor, ``mlp_extractor.forward_actor`` and ``action_net``.

        Without gradients (``torch.no_grad``, ``inference_mode``) the members' stacked weights
        are cached and reused until one of these changes them: any optimizer step in the
        process (counted by a global post-step hook: the fused Adam kernel does not bump the
        tensors' version counters), an in-place write to a member's parameter or buffer (its
        autograd version: ``load_state_dict``, edits under ``no_grad``), a tensor moved or
        re-pointed (its storage address: ``.to()``, ``.data = ...``), a ``load_state_dict``
        of the ensemble (``assign=True`` too), ``train(False)`` after training, or
        :meth:`invalidate_cache`. With gradients enabled the weights are stacked afresh from
        the members' own tensors, so the scores are differentiable.

        Falls back to :meth:`member_scores_loop` (with a warning, for the policy's lifetime)
        where ``vmap`` cannot run the members.

        Args:
            obs: A batch of observations (tensors, or a dict of them for a Dict space).

        Returns:
            A tensor of shape (K, n, d), d the action net's output size.
        """
        if self._cache.vmap_failed:
            return self.member_scores_loop(obs)
        try:
            return self._member_scores_vmap(obs)
        except Exception as error:  # vmap's failures come as several exception types
            scores = self.member_scores_loop(obs)  # raises if the observation is at fault
            self._cache.vmap_failed = True
            self.invalidate_cache()
            warnings.warn(
                f"EnsemblePolicy: torch.func.vmap cannot batch the members "
                f"({type(error).__name__}: {error}); their scores are computed one member at "
                "a time from now on.",
                RuntimeWarning,
                stacklevel=2,
            )
            return scores

    def member_scores_loop(self, obs: PyTorchObs) -> torch.Tensor:
        """:meth:`member_scores` computed one member at a time (the reference and fallback)."""
        scores = []
        for member in self.member_list():
            features = BaseModel.extract_features(member, obs, member.pi_features_extractor)
            scores.append(member.action_net(member.mlp_extractor.forward_actor(features)))
        return torch.stack(scores)

    # ------------------------------------------------------------------ actions
    def _obs_tensor(self, obs: Any) -> PyTorchObs:
        """Tensors pass as they are; numpy observations are converted as ``predict`` does."""
        if isinstance(obs, torch.Tensor):
            return obs
        if isinstance(obs, dict) and all(isinstance(v, torch.Tensor) for v in obs.values()):
            return obs
        return self.obs_to_tensor(obs)[0]

    def _clip(self, means: torch.Tensor) -> torch.Tensor:
        """Box means clipped to the bounds (as ``predict`` clips actions)."""
        assert isinstance(self.action_space, spaces.Box)
        low = torch.as_tensor(self.action_space.low.reshape(-1), device=means.device)
        high = torch.as_tensor(self.action_space.high.reshape(-1), device=means.device)
        return torch.minimum(torch.maximum(means, low.to(means.dtype)), high.to(means.dtype))

    def member_actions(self, obs: Any) -> np.ndarray:
        """Every member's deterministic action.

        Discrete: the argmax of its logits; Box: its Gaussian mean clipped to the bounds;
        MultiBinary: its logits above 0.

        Args:
            obs: A batch of observations (numpy, converted as ``predict`` converts them, or
                tensors).

        Returns:
            An array of shape (K, n, *action_shape), of the action space's dtype.
        """
        with torch.no_grad():
            scores = self.member_scores(self._obs_tensor(obs))
            if isinstance(self.action_space, spaces.Discrete):
                actions = scores.argmax(dim=-1)
            elif isinstance(self.action_space, spaces.Box):
                actions = self._clip(scores)
            else:
                actions = scores > 0
        shape = (self.n_members, -1, *(self.action_space.shape or ()))
        return actions.cpu().numpy().reshape(shape).astype(self.action_space.dtype)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> torch.Tensor:
        """The ensemble's action (see the class); stochastic: one uniformly drawn member's."""
        if not deterministic:
            k = int(torch.randint(self.n_members, ()).item())
            return self.member_list()[k]._predict(observation, deterministic=False)
        return self._pooled(self.member_scores(observation))

    def _pooled(self, scores: torch.Tensor) -> torch.Tensor:
        """The ensemble's deterministic action from the members' scores (K, n, d)."""
        if isinstance(self.action_space, spaces.Discrete):
            return torch.softmax(scores, dim=-1).mean(dim=0).argmax(dim=-1)
        if isinstance(self.action_space, spaces.Box):
            return scores.mean(dim=0)
        return (torch.sigmoid(scores).mean(dim=0) > 0.5).to(scores.dtype)

    def act_and_disagree(self, obs: np.ndarray | dict[str, np.ndarray]) -> tuple[Any, np.ndarray]:
        """``predict(obs, deterministic=True)[0]`` and :meth:`disagreement`, in one forward pass.

        The robot-gated trainers need both at every step; the members' scores are computed once.

        Args:
            obs: A batch of numpy observations (a VecEnv's).

        Returns:
            The actions as ``predict`` returns them, and the disagreement per observation.
        """
        if self.training or any(member.training for member in self.members):
            self.set_training_mode(False)  # as predict does
        with torch.no_grad():
            scores = self.member_scores(self._obs_tensor(obs))
            actions = self._pooled(scores).cpu().numpy()
            spread = self._spread(scores)
        actions = actions.reshape((-1, *(self.action_space.shape or ())))
        if isinstance(self.action_space, spaces.Box):
            actions = np.clip(actions, self.action_space.low, self.action_space.high)
        return actions, spread

    def disagreement(self, obs: Any) -> np.ndarray:
        """The members' disagreement per observation: the novelty signal of robot gating.

        Variances are across the members (population variance, divided by K):

        - Box: the mean over action dimensions of the variance of the members' actions
          (their means clipped to the bounds, as :meth:`member_actions`), each dimension
          divided by half its range, ``(high - low) / 2`` (1 where the range is infinite or
          zero): unit free, at most 1 for bounded actions (ThriftyDAgger's novelty).
        - Discrete: the variance of the members' probability vectors summed over the classes,
          ``mean_k |p_k - p_bar|^2``: 0 when they agree, at most ``1 - 1/K`` when each puts
          all its mass on its own action.
        - MultiBinary: the variance of the members' Bernoulli probabilities summed over the
          bits.

        Args:
            obs: A batch of observations (numpy or tensors).

        Returns:
            A float64 array of shape (n,), 0 where all members agree.
        """
        with torch.no_grad():
            return self._spread(self.member_scores(self._obs_tensor(obs)))

    def _spread(self, scores: torch.Tensor) -> np.ndarray:
        """:meth:`disagreement` from the members' scores (K, n, d)."""
        if isinstance(self.action_space, spaces.Box):
            half_range = (self.action_space.high - self.action_space.low).reshape(-1) / 2.0
            usable = np.isfinite(half_range) & (half_range > 0)
            scale = torch.as_tensor(
                np.where(usable, half_range, 1.0), dtype=scores.dtype, device=scores.device
            )
            value = (self._clip(scores) / scale).var(dim=0, correction=0).mean(dim=-1)
        else:
            if isinstance(self.action_space, spaces.Discrete):
                probabilities = torch.softmax(scores, dim=-1)
            else:
                probabilities = torch.sigmoid(scores)
            value = probabilities.var(dim=0, correction=0).sum(dim=-1)
        return value.cpu().numpy().astype(np.float64)

    # ------------------------------------------------------------------ losses
    def imitation_losses_per_member(self, batch: dict[str, Any]) -> torch.Tensor:
        """Each member's negative log-likelihood of ``batch["actions"]``.

        Args:
            batch: Tensors with ``obs`` and ``actions``
                (:func:`~dagger_gym.learners.losses.batch_to_torch`).

        Returns:
            A tensor of shape (K, n).
        """
        obs, actions = batch["obs"], batch["actions"]
        if not isinstance(self.action_space, spaces.Discrete):
            actions = actions.float()  # Gaussian and Bernoulli log-probabilities take floats
        losses = []
        for member in self.member_list():
            log_prob = member.get_distribution(obs).log_prob(actions)
            if log_prob.dim() > 1:
                log_prob = log_prob.sum(dim=tuple(range(1, log_prob.dim())))
            losses.append(-log_prob)
        return torch.stack(losses)

    def bootstrap_loss(self, batch: dict[str, Any], weights: torch.Tensor) -> torch.Tensor:
        """The members' losses weighed by their bootstrap weights, summed over the members.

        Args:
            batch: Tensors with ``obs`` and ``actions``.
            weights: The (K, n) weights (:class:`BootstrapTable` rows of the batch's samples).

        Returns:
            A tensor of shape (n,): ``sum_k weights[k, i] * loss[k, i]``.

        Raises:
            ValueError: For weights of another shape.
        """
        losses = self.imitation_losses_per_member(batch)
        weights = torch.as_tensor(weights, dtype=losses.dtype, device=losses.device)
        if weights.shape != losses.shape:
            raise ValueError(
                f"weights must have shape (n_members, batch) = {tuple(losses.shape)}, got "
                f"{tuple(weights.shape)}: one weight per member and sample."
            )
        return (weights * losses).sum(dim=0)

    def imitation_loss(self, obs: PyTorchObs, actions: torch.Tensor) -> torch.Tensor:
        """The mean over the members of their negative log-likelihoods, shape (n,).

        The default learner's loss (it trains every member on every sample, no bootstrap).
        """
        return self.imitation_losses_per_member({"obs": obs, "actions": actions}).mean(dim=0)
