"""The ensemble's members stacked for one batched forward pass, and when to restack them.

:meth:`~dagger_gym.policies.ensemble.EnsemblePolicy.member_scores` maps one actor path over the
members' stacked parameters (``torch.func.vmap`` of ``torch.func.functional_call``). The stacked
copy is kept while it is current: no optimizer has stepped since (the fused Adam kernel does not
bump the parameters' version counters, so every step is counted by a global post-step hook) and
no member tensor was written in place or replaced.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
from collections.abc import Sequence
from typing import Any

import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn
from torch.optim.optimizer import register_optimizer_step_post_hook

__all__ = ["ActorPath", "StackCache", "Stacked", "stacked_scores", "watch_optimizer_steps"]

_optimizer_steps = 0
"""Optimizer steps taken in this process since the first ensemble was built."""
_step_hook: Any = None


def _count_step(optimizer: torch.optim.Optimizer, args: Any, kwargs: Any) -> None:
    global _optimizer_steps
    _optimizer_steps += 1


def watch_optimizer_steps() -> None:
    """Count every optimizer step (a global post-step hook, registered once per process).

    The fused Adam kernel (which the learners switch Adam to) updates the parameters without
    bumping their autograd version counters, so the versions alone cannot tell that an
    optimizer stepped: the count can.
    """
    global _step_hook
    if _step_hook is None:
        _step_hook = register_optimizer_step_post_hook(_count_step)


class ActorPath(nn.Module):
    """A member's actor path as a module: what ``functional_call`` maps over the members.

    The wrapped member lives on the meta device (no storage): every parameter and buffer is
    supplied by ``functional_call``. The observation is already preprocessed.
    """

    def __init__(self, member: ActorCriticPolicy) -> None:
        super().__init__()
        self.member = member

    def forward(self, preprocessed: Any) -> torch.Tensor:
        """The member's action-net output for a preprocessed observation batch."""
        member = self.member
        features = member.pi_features_extractor(preprocessed)
        return member.action_net(member.mlp_extractor.forward_actor(features))


@dataclasses.dataclass
class StackCache:
    """What :meth:`EnsemblePolicy.member_scores` keeps between calls (never a submodule).

    A plain object, so that the meta actor is not registered as a submodule of the policy
    (it would join its ``state_dict`` and ``parameters``); neither pickled nor deep-copied.
    """

    actor: ActorPath | None = None
    """The members' actor path on the meta device, built at the first batched call."""
    stacked: Stacked | None = None
    """The members' stacked weights (None: stack them at the next call)."""
    vmap_failed: bool = False
    """Whether ``vmap`` failed on these members (the loop is used from then on)."""


@dataclasses.dataclass
class Stacked:
    """The members' stacked parameters and buffers, and what they were stacked from."""

    params: dict[str, torch.Tensor]
    buffers: dict[str, torch.Tensor]
    tensors: tuple[torch.Tensor, ...]
    stamp: tuple[tuple[int, int], ...]
    steps: int

    def current(self) -> bool:
        """Whether no optimizer stepped and no tensor was changed or replaced since stacking."""
        return self.steps == steps_taken() and self.stamp == stamp(self.tensors)


def stamp(tensors: tuple[torch.Tensor, ...]) -> tuple[tuple[int, int], ...]:
    """Each tensor's autograd version (bumped by in-place writes) and storage address."""
    return tuple((tensor._version, tensor.data_ptr()) for tensor in tensors)


def steps_taken() -> int:
    """Optimizer steps counted so far (:func:`watch_optimizer_steps`)."""
    return _optimizer_steps


def stacked_scores(
    members: Sequence[ActorCriticPolicy], cache: StackCache, preprocessed: Any
) -> torch.Tensor:
    """Every member's action-net output in one ``vmap`` over the stacked members, (K, n, d).

    Without gradients the stacked weights in ``cache`` are reused while current (and
    restacked otherwise); with gradients they are stacked afresh from the members' own tensors,
    so that the scores are differentiable.

    Args:
        members: The ensemble's members.
        cache: The ensemble's cache (the meta actor, the stacked weights).
        preprocessed: The observations, preprocessed as SB3's ``preprocess_obs`` does.
    """
    if torch.is_grad_enabled():
        params, buffers = _stack_with_grad(members)
    else:
        stacked = _stack(members, cache)
        params, buffers = stacked.params, stacked.buffers
    if cache.actor is None:
        cache.actor = ActorPath(copy.deepcopy(members[0]).to("meta"))
    actor = cache.actor

    def one(p: dict[str, torch.Tensor], b: dict[str, torch.Tensor], x: Any) -> torch.Tensor:
        return torch.func.functional_call(actor, (p, b), (x,))

    batched = torch.func.vmap(one, in_dims=(0, 0, None), randomness="different")
    return batched(params, buffers, preprocessed)


def _stack(members: Sequence[ActorCriticPolicy], cache: StackCache) -> Stacked:
    """The members' stacked weights: the cached ones while current, else stacked anew."""
    stacked = cache.stacked
    if stacked is not None and stacked.current():
        return stacked
    with torch.no_grad():
        params, buffers = torch.func.stack_module_state(list(members))
    tensors = tuple(
        itertools.chain.from_iterable(
            itertools.chain(member.parameters(), member.buffers()) for member in members
        )
    )
    stacked = Stacked(
        params={f"member.{name}": value.detach() for name, value in params.items()},
        buffers={f"member.{name}": value for name, value in buffers.items()},
        tensors=tensors,
        stamp=stamp(tensors),
        steps=steps_taken(),
    )
    cache.stacked = stacked
    return stacked


def _stack_with_grad(
    members: Sequence[ActorCriticPolicy],
) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
    """The stacked state as a differentiable function of the members' own tensors."""
    named = [(dict(m.named_parameters()), dict(m.named_buffers())) for m in members]
    params = {f"member.{name}": torch.stack([p[name] for p, _ in named]) for name in named[0][0]}
    buffers = {f"member.{name}": torch.stack([b[name] for _, b in named]) for name in named[0][1]}
    return params, buffers
