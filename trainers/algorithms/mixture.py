"""The base of the mixture trainers (SMILe, SEARN): each round adds a policy to a mixture.

SMILe (§4.1) and SEARN (§3.4) keep a stochastic mixture of the expert and the policies trained
so far. Round n runs the current mixture (the expert included, drawn per env and per step),
trains a *new* component on that round's data only, and mixes it in; what they return is the
mixture without the expert, renormalised. Here the trainer's ``policy`` is a
:class:`~dagger_gym.policies.MixturePolicy` whose ``predict`` never calls the expert (its share
``expert_weight`` is used only during collection), and the policy given by the user
(``"MlpPolicy"``, ...) is the class of the components.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch

from dagger_gym.policies import MixturePolicy
from dagger_gym.trainers.imitation.arguments import refuse_hedge
from dagger_gym.trainers.imitation.base import ImitationAlgorithm, round_only_defaults

__all__ = ["MixtureTrainer"]


class MixtureTrainer(ImitationAlgorithm):
    """Rounds that each train a new component on the round's data and mix it in.

    Args:
        policy: The components' policy class or alias (``"MlpPolicy"``, ...).
        env: An env id, a Gymnasium env or a VecEnv.
        expert: The expert pi* (default: the one shipped for the task).
        alpha: The mixing rate of the reference (0 < alpha <= 1).
        warm_start: Initialise each new component from the previous one's weights (a faster
            start; the component is still fitted on its own round's data only).
        **kwargs: See :class:`~dagger_gym.trainers.imitation.base.ImitationAlgorithm`. The default
            learner fits each component with gradient steps on the new round's data only
            (``learner="ogd"`` without step-size decay); ``return_best`` defaults to False: the
            reference returns the final mixture.
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        expert: Any = None,
        alpha: float = 0.1,
        warm_start: bool = True,
        **kwargs: Any,
    ) -> None:
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"alpha must lie in (0, 1], got {alpha}.")
        self.alpha = float(alpha)
        self.warm_start = warm_start
        refuse_hedge(type(self).__name__, kwargs.get("learner"))
        super().__init__(policy, env, expert, **round_only_defaults(kwargs))

    # ------------------------------------------------------------------ the mixture policy
    replica_attributes = ("alpha", "component_class", "component_kwargs", "warm_start")

    def _setup_model(self) -> None:
        if not (
            isinstance(self.policy_class, type) and issubclass(self.policy_class, MixturePolicy)
        ):
            self.component_class = self.policy_class
            self.component_kwargs = dict(self.policy_kwargs)
            self.policy_class = MixturePolicy  # type: ignore[assignment]
            self.policy_kwargs = {"expert_weight": 1.0, "draw": "step", "seed": self.seed}
        super()._setup_model()

    def _new_component(self) -> torch.nn.Module:
        component = self.component_class(  # type: ignore[operator]
            self.observation_space, self.action_space, self.lr_schedule, **self.component_kwargs
        ).to(self.device)
        mixture: MixturePolicy = self.policy  # type: ignore[assignment]
        if self.warm_start and mixture.n_components:
            component.load_state_dict(mixture.components[-1].state_dict())
        return component

    def _trained_module(self) -> tuple[torch.nn.Module, torch.optim.Optimizer | None]:
        """A new component each round, trained on that round's data only."""
        component = self._new_component()
        return component, component.optimizer

    def _sync_policy_kwargs(self) -> None:
        """Keep ``policy_kwargs`` describing the current mixture, so that ``load`` rebuilds it."""
        parameters = self.policy._get_constructor_parameters()
        self.policy_kwargs = {
            key: value
            for key, value in parameters.items()
            if key not in ("observation_space", "action_space", "lr_schedule")
        }

    def _snapshot_policy(self) -> Any:
        for module in self.policy.modules():
            # SB3 keeps the last batch's distribution, graph and all, which deepcopy refuses
            # (its predict replaces it, but with Ray the driver's policy never predicts).
            dist = getattr(module, "action_dist", None)
            if getattr(dist, "distribution", None) is not None:
                dist.distribution = None  # type: ignore[union-attr]
        return copy.deepcopy(self.policy), copy.deepcopy(self.policy_kwargs)

    def _restore_policy(self, snapshot: Any) -> None:
        self.policy, self.policy_kwargs = snapshot

    # ------------------------------------------------------------------ a round
    def _behaviour_actions(self, obs: Any, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The mixture with the expert: one draw per env and per step (pi^(n-1) of §4.1)."""
        mixture: MixturePolicy = self.policy  # type: ignore[assignment]
        indices = mixture.components_for(self._uniform(len(labels)))
        from_expert = indices < 0
        if from_expert.all():
            return labels, from_expert
        actions = mixture.predict_components(
            obs, indices, deterministic=self.deterministic_collection
        )
        return self._mix(labels, actions, from_expert), from_expert

    def _update_policy(self, new_indices: np.ndarray) -> dict[str, float]:
        """Fit a new component on D_n only, then mix it in (:meth:`_mix_in`)."""
        assert self.dataset is not None and self.learner is not None
        component = self._attach_learner()
        stats = self.learner.update(self.dataset, new_indices, self._round)
        self._mix_in(component)
        self._sync_policy_kwargs()
        mixture: MixturePolicy = self.policy  # type: ignore[assignment]
        stats.update({"expert_weight": mixture.expert_weight, "components": mixture.n_components})
        return stats

    def _mix_in(self, component: torch.nn.Module) -> None:
        raise NotImplementedError
