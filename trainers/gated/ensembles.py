"""The ensemble of policies the ensemble-gated trainers train (EnsembleDAgger, ThriftyDAgger).

The trainer's policy is an :class:`~dagger_gym.policies.ensemble.EnsemblePolicy` of K members of
the policy class asked for (``"MlpPolicy"`` gives K MLPs); the project's online learner trains
them all at once, each member's loss weighed by its own Poisson(1) bootstrap weight per row of
D (:class:`~dagger_gym.policies.ensemble.BootstrapTable`, the online bootstrap), so that the
members disagree where D says little. The members act in one batched forward pass.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from dagger_gym.policies.ensemble import BootstrapTable, EnsemblePolicy

__all__ = ["BootstrapLoss", "ensemble_arguments"]


def ensemble_arguments(
    trainer_class: type,
    policy: Any,
    policy_kwargs: dict[str, Any] | None,
    n_members: int,
    seed: int | None,
) -> tuple[type[EnsemblePolicy], dict[str, Any]]:
    """The ensemble policy class and its ``policy_kwargs`` for a trainer's ``policy`` argument.

    Args:
        trainer_class: The trainer (its ``policy_aliases`` name the member classes).
        policy: ``"MlpPolicy"``, ``"MultiInputPolicy"``, ``"CnnPolicy"``, an actor-critic
            class, or :class:`EnsemblePolicy` itself (then ``policy_kwargs`` are its own, as a
            loaded model passes them).
        policy_kwargs: The members' keyword arguments.
        n_members: K.
        seed: The members' seeds start here.
    """
    if policy is EnsemblePolicy or policy == "EnsemblePolicy":
        return EnsemblePolicy, dict(policy_kwargs or {})
    aliases = trainer_class.policy_aliases  # type: ignore[attr-defined]
    member = aliases.get(policy, policy) if isinstance(policy, str) else policy
    if isinstance(member, str):
        raise ValueError(
            f"Unknown policy {policy!r} for the ensemble's members: use one of "
            f"{sorted(k for k in aliases if k != 'LinearPolicy')} or an actor-critic class."
        )
    kwargs = {
        "member_class": member,
        "n_members": n_members,
        "member_kwargs": dict(policy_kwargs or {}),
        "seed": seed,
    }
    return EnsemblePolicy, kwargs


class BootstrapLoss:
    """The learner's per-sample loss: each member's NLL weighed by its bootstrap weights.

    Args:
        table: The bootstrap weights of D's rows.
    """

    def __init__(self, table: BootstrapTable) -> None:
        self.table = table

    def __call__(self, policy: Any, batch: dict[str, Any]) -> torch.Tensor:
        """Per-sample losses (summed over the members) of a learner's batch (with ``rows``)."""
        weights = torch.from_numpy(self.table.weights(batch["rows"].numpy()))
        return policy.bootstrap_loss(batch, weights) / self.table.n_members


class EnsembleTrainer:
    """A mixin of an imitation trainer whose policy is a bootstrapped ensemble.

    The subclass's ``__init__`` calls :meth:`_ensemble_init` to turn ``policy`` and
    ``policy_kwargs`` into the ensemble's before calling the trainer's constructor.
    """

    seed: int | None
    policy: Any
    deterministic_collection: bool
    _rollout_stream: Any
    _step_learner_actions: Any
    _step_novelty: tuple[Any, np.ndarray] | None = None
    """The last step's observations and the disagreement computed with their actions."""

    @staticmethod
    def _ensemble_init(
        trainer_class: type, policy: Any, kwargs: dict[str, Any], n_members: int
    ) -> Any:
        """Replace ``policy`` and ``kwargs["policy_kwargs"]`` by the ensemble's; return it."""
        if isinstance(n_members, bool) or not isinstance(n_members, int) or n_members < 2:
            raise ValueError(
                f"n_members must be a whole number >= 2 (an ensemble's disagreement needs two "
                f"members), got {n_members!r}."
            )
        policy_class, kwargs["policy_kwargs"] = ensemble_arguments(
            trainer_class, policy, kwargs.get("policy_kwargs"), n_members, kwargs.get("seed")
        )
        return policy_class

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_step_novelty"]  # type: ignore[misc]

    def _loss_fn(self) -> Any:
        return BootstrapLoss(BootstrapTable(self.policy.n_members, self.seed))

    def _learner_actions(self, obs: Any) -> np.ndarray:
        # The ensemble's actions and its disagreement from one forward pass of the members:
        # the gate reads the disagreement of this step's observations (:meth:`_novelty`).
        if not self.deterministic_collection or self._rollout_stream is not None:
            return super()._learner_actions(obs)  # type: ignore[misc]
        actions, novelty = self.policy.act_and_disagree(obs)
        self._step_novelty = (obs, novelty)
        self._step_learner_actions = actions  # the account's gate precision reads them
        return np.asarray(actions)

    def _novelty(self, obs: Any) -> Any:
        """The members' disagreement at ``obs`` (:meth:`EnsemblePolicy.disagreement`)."""
        step = self._step_novelty
        if step is not None and step[0] is obs:  # computed with this step's actions
            return step[1]
        return self.policy.disagreement(obs)
