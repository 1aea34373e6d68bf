"""``learner="hedge"`` from a trainer: the policy becomes a mixture of fixed candidates (§3.1).

Hedge trains no module: it sets the weights of a mixture of fixed policies. A trainer given
``learner="hedge"`` (DAgger, BC) therefore holds a :class:`~dagger_gym.policies.MixturePolicy`
of the candidates instead of a policy of its own class.
"""

from __future__ import annotations

from typing import Any

from dagger_gym.learners.hedge import Hedge
from dagger_gym.policies import MixturePolicy

__all__ = ["use_fixed_mixture"]


def use_fixed_mixture(trainer: Any, hedge: Hedge) -> None:
    """``learner="hedge"``: the policy is a mixture of the fixed candidates Hedge reweighs.

    The candidates (``learner_kwargs={"candidates": [...]}``, SB3 policies or models) become
    the mixture's components, recorded in ``policy_kwargs`` so that a saved model rebuilds
    it; a loaded model's Hedge reweighs the rebuilt components.
    """
    if isinstance(trainer.policy, MixturePolicy):
        return  # rebuilt from policy_kwargs by load
    if hedge.candidates is None:
        raise ValueError(
            f"learner='hedge' reweighs a fixed set of policies: pass them with "
            f"learner_kwargs={{'candidates': [policy_or_model, ...]}} to {type(trainer).__name__}."
        )
    mixture = MixturePolicy.of_policies(hedge.candidates, trainer.lr_schedule, seed=trainer.seed)
    trainer.policy = mixture.to(trainer.device)  # type: ignore[assignment]
    trainer.policy_class = MixturePolicy  # type: ignore[assignment]
    parameters = mixture._get_constructor_parameters()
    trainer.policy_kwargs = {
        k: v
        for k, v in parameters.items()
        if k not in ("observation_space", "action_space", "lr_schedule")
    }
    hedge.candidates = None  # the mixture's components, from now on
    trainer.learner_kwargs = {k: v for k, v in trainer.learner_kwargs.items() if k != "candidates"}
    if isinstance(trainer._learner_arg, Hedge):
        trainer._learner_arg = "hedge"
        trainer.learner_kwargs = {"eta": hedge.eta, "loss_max": hedge.loss_max}
