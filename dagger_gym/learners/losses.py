"""Per-sample imitation losses and the numpy -> torch batch conversion.

The default loss is the negative log-likelihood of the expert's action under the policy's
action distribution: cross-entropy for discrete actions, Gaussian NLL for continuous ones
(reference §3.3: supervised learning of the expert's actions). A policy may define its own
``imitation_loss(obs, actions)`` (the linear policies' hinge, logistic and ridge losses do).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from stable_baselines3.common.distributions import CategoricalDistribution
from stable_baselines3.common.policies import ActorCriticPolicy, BaseModel
from torch import nn

from dagger_gym.policies.protocol import (
    TrainablePolicy,
    has_action_scores,
    has_distribution,
    has_own_cost_sensitive_loss,
    has_own_loss,
)

__all__ = [
    "action_scores",
    "batch_to_torch",
    "cost_regression_losses",
    "cost_sensitive_losses",
    "imitation_losses",
]


def batch_to_torch(batch: dict[str, Any], device: torch.device) -> dict[str, Any]:
    """Convert a dataset batch (numpy) to tensors on ``device``, keeping observation dtypes.

    Observations keep their dtype (uint8 images are normalised by the SB3 policy's own
    preprocessing), actions become int64 (discrete) or float32.
    """
    out: dict[str, Any] = {}
    obs = batch["obs"]
    if isinstance(obs, dict):
        out["obs"] = {key: torch.as_tensor(np.asarray(v), device=device) for key, v in obs.items()}
    else:
        out["obs"] = torch.as_tensor(np.asarray(obs), device=device)
    for key, value in batch.items():
        if key == "obs":
            continue
        array = np.asarray(value)
        if key == "actions" and np.issubdtype(array.dtype, np.integer):
            out[key] = torch.as_tensor(array.astype(np.int64), device=device)
        else:
            out[key] = torch.as_tensor(array.astype(np.float32, copy=False), device=device)
    return out


def imitation_losses(policy: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
    """Negative log-likelihood of the expert's actions, one value per sample.

    Args:
        policy: An SB3 policy (a :class:`~dagger_gym.policies.TrainablePolicy`: anything with
            ``get_distribution``) or a module with its own ``imitation_loss(obs, actions)``
            (:class:`~dagger_gym.policies.protocol.SupportsImitationLoss`).
        batch: Tensors from :func:`batch_to_torch`.

    Returns:
        A 1-D tensor of per-sample losses.

    Raises:
        TypeError: For a module with neither, or a composite policy (train a component).
    """
    if has_own_loss(policy):
        return policy.imitation_loss(batch["obs"], batch["actions"])
    if _plain_categorical(policy):
        # The same cross-entropy as the Categorical distribution's log-probability (to float32
        # rounding), without building the distribution and validating its arguments each step.
        return nn.functional.cross_entropy(
            action_scores(policy, batch["obs"]), batch["actions"].long(), reduction="none"
        )
    # A composite's get_distribution raises, naming the component to train instead.
    distribution = _distribution_policy(policy, "imitation_loss(obs, actions)").get_distribution(
        batch["obs"]
    )
    actions = batch["actions"]
    if not torch.is_floating_point(actions) and _needs_float(distribution):
        actions = actions.float()
    log_prob = distribution.log_prob(actions)
    if log_prob.dim() > 1:
        log_prob = log_prob.sum(dim=tuple(range(1, log_prob.dim())))
    return -log_prob


def _plain_categorical(policy: nn.Module) -> bool:
    """An SB3 actor-critic policy over Discrete actions whose distribution is SB3's own."""
    return (
        isinstance(policy, ActorCriticPolicy)
        and isinstance(policy.action_dist, CategoricalDistribution)
        and type(policy).get_distribution is ActorCriticPolicy.get_distribution
        and type(policy)._get_action_dist_from_latent
        is ActorCriticPolicy._get_action_dist_from_latent
    )


def _needs_float(distribution: Any) -> bool:
    return type(distribution).__name__ in {"BernoulliDistribution", "DiagGaussianDistribution"}


def _distribution_policy(policy: nn.Module, own_loss: str) -> TrainablePolicy:
    """``policy`` as a :class:`~dagger_gym.policies.TrainablePolicy`, or a TypeError."""
    if not has_distribution(policy):
        raise TypeError(
            f"{type(policy).__name__} has no action distribution (get_distribution(obs), as SB3 "
            f"policies have) and no {own_loss} of its own: define one, or give the learner a "
            "loss_fn for this module."
        )
    return policy


def cost_sensitive_losses(policy: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
    """Cost-sensitive classification loss for discrete actions, one value per sample.

    A reduction to weighted classification (the reference's "cost-sensitive classifier",
    §3.4): each sample pushes the policy toward its cheapest action with the weight
    ``max(cost) - min(cost)`` (the regret of the worst choice), plus the expected excess cost
    ``sum_a pi(a|s) (c(a) - min c)``, which is what a cost-sensitive learner must make small.
    Both are divided by the batch's mean weight, so the loss does not depend on the scale of
    the costs (returns of hundreds or Hamming losses of one). Policies with their own
    ``cost_sensitive_loss(obs, costs)`` (linear ones) use it.

    Args:
        policy: An SB3 policy over a discrete action space, or a module with
            ``cost_sensitive_loss``.
        batch: Tensors with ``obs`` and ``costs`` (one cost per action).

    Returns:
        A 1-D tensor of per-sample losses.
    """
    costs = batch["costs"]
    if has_own_cost_sensitive_loss(policy):
        return policy.cost_sensitive_loss(batch["obs"], costs)
    distribution = _distribution_policy(policy, "cost_sensitive_loss(obs, costs)").get_distribution(
        batch["obs"]
    )
    logits = distribution.distribution.logits
    excess = costs - costs.min(dim=1, keepdim=True).values
    gap = excess.max(dim=1).values
    cheapest = costs.argmin(dim=1)
    cross_entropy = nn.functional.cross_entropy(logits, cheapest, reduction="none")
    expected_excess = (torch.softmax(logits, dim=1) * excess).sum(dim=1)
    scale = gap.mean().clamp_min(1e-8)
    return (gap * cross_entropy + expected_excess) / scale


def action_scores(policy: nn.Module, obs: Any) -> torch.Tensor:
    """The policy's raw per-action scores (its greedy action is their argmax).

    SB3 actor-critic policies: the action net's unnormalised logits; modules with their own
    ``action_scores(obs)`` (:class:`~dagger_gym.policies.protocol.SupportsActionScores`, e.g.
    linear policies): those.

    Raises:
        TypeError: For any other module.
    """
    if isinstance(policy, ActorCriticPolicy):
        # BaseModel's extract_features, as ActorCriticPolicy.get_distribution calls it: the
        # subclass's returns (actor, critic) features when they are not shared.
        features = BaseModel.extract_features(policy, obs, policy.pi_features_extractor)
        latent = policy.mlp_extractor.forward_actor(features)
        return policy.action_net(latent)
    if has_action_scores(policy):
        return policy.action_scores(obs)
    raise TypeError(
        f"{type(policy).__name__} has no per-action scores: use an SB3 actor-critic policy or a "
        "LinearPolicy, or define action_scores(obs)."
    )


def cost_regression_losses(
    policy: nn.Module, batch: dict[str, Any], scale: float = 1.0
) -> torch.Tensor:
    """Regression of the observed costs-to-go on the policy's scores, one value per sample.

    For partial feedback (AggreVaTe's uniform exploration: the cost of one action per state
    is known, the others are NaN): the score of action a is trained toward ``-cost(a) / scale``
    on the observed entries, so acting greedily on the scores picks the cheapest predicted
    action (Ross & Bagnell 2014, cost-sensitive classification by regression).

    Args:
        policy: An SB3 policy over a discrete action space, or a linear policy.
        batch: Tensors with ``obs`` and ``costs`` (NaN where a cost is unknown).
        scale: Divides the costs (e.g. the rollout horizon), so targets are of order 1.

    Returns:
        A 1-D tensor of per-sample losses.
    """
    costs = batch["costs"]
    observed = ~torch.isnan(costs)
    scores = action_scores(policy, batch["obs"])
    targets = -torch.nan_to_num(costs, nan=0.0) / scale
    squared = torch.where(observed, (scores - targets) ** 2, torch.zeros_like(scores))
    return squared.sum(dim=1) / observed.sum(dim=1).clamp_min(1)
