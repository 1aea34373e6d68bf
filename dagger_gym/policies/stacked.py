"""The ensemble's members stacked for one batched forward pass, and when to restack them.

:meth:`~dagger_gym.policies.ensemble.EnsemblePolicy.member_scores` maps one actor path over the
members' stacked parameters (``torch.func.vmap`` of ``torch.func.functional_call``). The stacked
copy is kept while it is current: no optimizer has stepped since (the fused Adam kernel does not
bump the parameters' version counters, so every step is counted by a global post-step hook) and
no member tensor was written in place or replaced.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn
from torch.optim.optimizer import register_optimizer_step_post_hook

__all__ = ["ActorPath", "StackCache", "Stacked", "stamp", "steps_taken", "watch_optimizer_steps"]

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
