"""SMILe: Stochastic Mixing Iterative Learning (reference §4.1; Ross & Bagnell 2010)."""

from __future__ import annotations

import torch

from dagger_gym.policies import MixturePolicy
from dagger_gym.trainers.algorithms.mixture import MixtureTrainer

__all__ = ["SMILe"]


class SMILe(MixtureTrainer):
    """SMILe: pi^n = (1 - alpha)^n pi* + alpha sum_(j <= n) (1 - alpha)^(j - 1) pi_hat_j.

    pi^0 is the expert. Round n runs pi^(n-1) (a component, or the expert, drawn per env and
    per step), labels the visited states with the expert, trains pi_hat_n on them (this round's
    data only) and gives it the mass alpha (1 - alpha)^(n-1) taken from the expert. ``predict``
    is the returned policy: the mixture without the expert, renormalised.

    Args:
        policy: The components' policy (``"MlpPolicy"``, ...).
        env: An env id, a Gymnasium env or a VecEnv.
        expert: The expert (default: the one shipped for the task).
        alpha: The mixing rate (the reference's experiments use 0.1).
        **kwargs: See :class:`~dagger_gym.trainers.algorithms.mixture.MixtureTrainer`.
    """

    def _mix_in(self, component: torch.nn.Module) -> None:
        mixture: MixturePolicy = self.policy  # type: ignore[assignment]
        n, alpha = self._round, self.alpha
        mixture.add_component(component, alpha * (1.0 - alpha) ** (n - 1), copy_policy=False)  # type: ignore[arg-type]
        mixture.expert_weight = (1.0 - alpha) ** n
