"""A stochastic mixture of SB3 policies: SMILe's and SEARN's policies, DAgger's uniform mixture.

SMILe (reference §4.1) and SEARN (§3.4) grow a stochastic policy ``h_n = (1 - alpha) h_(n-1) +
alpha h'_n`` whose first element is the expert, and return "a renormalized classifier which do
not use the expert" (§3.4). The "uniform mixture" of §4.1 (footnote 1) picks a policy "at the
beginning of each trajectory and follow[s] [it] for the entire trajectory". The expert is not a
component (it may be a privileged planner): the mixture records its probability, and the trainer
draws it through :meth:`MixturePolicy.draw_components` and :meth:`MixturePolicy.predict_components`.
"""

from __future__ import annotations

import contextlib
import copy
from collections.abc import Iterator, Sequence
from typing import Any, ClassVar

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from dagger_gym.policies.nonstationary import (
    batch_size,
    component_actions,
    episode_starts,
    state_array,
)

__all__ = ["MixturePolicy"]

_DRAWS = ("step", "episode")
_SPACE_KEYS = ("observation_space", "action_space", "lr_schedule")


def _check_weights(weights: np.ndarray) -> None:
    if not np.all(np.isfinite(weights)) or np.any(weights < 0) or weights.sum() <= 0:
        raise ValueError(
            f"Component weights must be finite, non-negative and not all zero, got {weights}."
        )


class MixturePolicy(BasePolicy):
    """A stochastic mixture of learned policies (SMILe, SEARN, the uniform mixture of §4.1).

    :meth:`predict` is the mixture *with the expert removed*: it draws among the learned
    components only, with :attr:`weights`, and never calls an expert. The expert's share
    ``expert_weight`` is used by the trainer during collection (:meth:`draw_components`).

    ``predict(deterministic=True)`` still draws the component at random (a mixture is
    stochastic by definition); only the chosen component acts deterministically.

    The mixture is not trained directly: :meth:`imitation_loss` raises; train a component (each
    keeps its own ``optimizer``) and add it with :meth:`add_component` or :meth:`mix_in`.

    Saving: ``_get_constructor_parameters()`` lists every component's class and arguments, and
    the weights are buffers, so ``state_dict`` snapshots carry them; components rebuilt from
    the parameters get SB3's dummy (zero) learning-rate schedule, as SB3's own loads do.

    Args:
        observation_space: Observation space of every component.
        action_space: Action space of every component.
        lr_schedule: Learning-rate schedule passed to components built from specs.
        component_specs: One ``{"policy_class": cls, "kwargs": {...}}`` per component, where
            ``kwargs`` are the constructor arguments besides the spaces and ``lr_schedule``.
        weights: Relative weights of the components (normalised); default uniform.
        expert_weight: Probability of the expert during collection, in [0, 1].
        draw: ``"step"`` draws a component per env and step (SMILe, SEARN); ``"episode"`` per
            env and episode (footnote 1 of §4.1), carrying the indices in the SB3 ``state``.
        seed: Seed of the generator of the draws (a rebuilt policy restarts from it).
    """

    composite: ClassVar[bool] = True
    """Trained one component at a time (:func:`~dagger_gym.policies.is_composite`)."""

    mixture_weights: torch.Tensor
    """The components' relative weights (a buffer: saved with ``state_dict``)."""
    mixture_expert_weight: torch.Tensor
    """The expert's probability during collection (a buffer)."""
    _rng: np.random.Generator

    def __init__(
        self,
        observation_space: spaces.Space[Any],
        action_space: spaces.Space[Any],
        lr_schedule: Schedule,
        component_specs: list[dict[str, Any]] | None = None,
        weights: Sequence[float] | None = None,
        expert_weight: float = 0.0,
        draw: str = "step",
        seed: int | None = None,
    ) -> None:
        super().__init__(observation_space, action_space)
        if draw not in _DRAWS:
            raise ValueError(f"draw must be one of {_DRAWS}, got {draw!r}.")
        self.draw = draw
        self.seed = seed
        self.lr_schedule = lr_schedule
        self.components = nn.ModuleList()
        self.component_specs: list[dict[str, Any]] = []
        for spec in component_specs or []:
            if not isinstance(spec, dict) or "policy_class" not in spec:
                raise ValueError(
                    "A component spec must be a dict {'policy_class': cls, 'kwargs': {...}}, "
                    f"got {spec!r}."
                )
            kwargs = copy.deepcopy(spec.get("kwargs") or {})
            self._append(
                spec["policy_class"](observation_space, action_space, lr_schedule, **kwargs), spec
            )
        self.register_buffer(
            "mixture_weights", torch.ones(len(self.components), dtype=torch.float64)
        )
        self.register_buffer("mixture_expert_weight", torch.zeros((), dtype=torch.float64))
        if weights is not None:
            self.set_weights(weights)
        self.expert_weight = expert_weight
        self.last_indices: np.ndarray | None = None
        """Component indices used by the last prediction (one per env)."""
        self.reseed(seed)

    @classmethod
    def of_policies(
        cls,
        policies: Sequence[Any],
        lr_schedule: Schedule,
        seed: int | None = None,
    ) -> MixturePolicy:
        """A uniform mixture over fixed policies (SB3 policies or models), for Hedge (§3.1).

        Args:
            policies: The candidates; an SB3 model stands for its ``policy``.
            lr_schedule: Learning-rate schedule recorded for rebuilding.
            seed: Seed of the component draws.

        Raises:
            ValueError: For no candidates, or candidates on different spaces.
        """
        modules = [getattr(p, "policy", p) for p in policies]
        if not modules:
            raise ValueError("A mixture of fixed policies needs at least one policy.")
        first = modules[0]
        mixture = cls(first.observation_space, first.action_space, lr_schedule, seed=seed)
        for module in modules:
            mixture.add_component(module, 1.0, copy_policy=False)
        return mixture

    # ------------------------------------------------------------------ components
    def _append(self, policy: BasePolicy, spec: dict[str, Any]) -> None:
        if policy.observation_space != self.observation_space or (
            policy.action_space != self.action_space
        ):
            raise ValueError(
                f"A component's spaces ({policy.observation_space}, {policy.action_space}) differ "
                f"from the mixture's ({self.observation_space}, {self.action_space}): build "
                "components on the mixture's spaces."
            )
        self.components.append(policy)
        self.component_specs.append(spec)

    def add_component(self, policy: BasePolicy, weight: float, copy_policy: bool = True) -> None:
        """Append a trained component with the relative (unnormalised) ``weight``.

        Its spec is recorded from ``policy._get_constructor_parameters()`` so that the mixture
        can be rebuilt; ``copy_policy`` stores a deep copy, so later training of ``policy``
        does not change the mixture.
        """
        params = dict(policy._get_constructor_parameters())
        kwargs = {k: v for k, v in params.items() if k not in _SPACE_KEYS}
        spec = {"policy_class": type(policy), "kwargs": copy.deepcopy(kwargs)}
        raw = np.append(self.mixture_weights.detach().cpu().numpy(), float(weight))
        _check_weights(raw)
        self._append(copy.deepcopy(policy) if copy_policy else policy, spec)
        self.set_weights(raw)

    def mix_in(self, policy: BasePolicy, alpha: float, copy_policy: bool = True) -> None:
        """SMILe/SEARN's update ``pi_n = (1 - alpha) pi_(n-1) + alpha pi'_n`` (§3.4, §4.1).

        Every probability, the expert's included, is scaled by ``1 - alpha`` and the new
        component gets ``alpha``. In an empty mixture it takes all the non-expert mass.
        """
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"alpha must be in (0, 1], got {alpha}.")
        expert = (1.0 - alpha) * self.expert_weight
        old = (1.0 - alpha) * (1.0 - self.expert_weight) * self.weights
        new = alpha if len(self.components) else 1.0 - expert
        self.add_component(policy, 1.0, copy_policy=copy_policy)
        self.set_weights([*old, new])
        self.expert_weight = expert

    @property
    def n_components(self) -> int:
        """Number of learned components."""
        return len(self.components)

    # ------------------------------------------------------------------ weights
    def set_weights(self, weights: Sequence[float] | np.ndarray) -> None:
        """Set the relative weights of the learned components (normalised on use).

        The mixture's side of :class:`~dagger_gym.policies.WeightedMixture` (Hedge sets them).
        """
        array = np.asarray(weights, dtype=np.float64).reshape(-1)
        if array.shape != (self.n_components,):
            raise ValueError(
                f"Got {array.size} weights for {self.n_components} components: give one weight "
                "per component."
            )
        if self.n_components:
            _check_weights(array)
        self.mixture_weights = torch.as_tensor(array, device=self.mixture_weights.device)

    @property
    def weights(self) -> np.ndarray:
        """Component weights normalised over the learned components (sum 1)."""
        raw = self.mixture_weights.detach().cpu().numpy().astype(np.float64)
        return raw / raw.sum() if raw.size else raw

    @property
    def expert_weight(self) -> float:
        """Probability of the expert during collection (not used by :meth:`predict`)."""
        return float(self.mixture_expert_weight)

    @expert_weight.setter
    def expert_weight(self, value: float) -> None:
        if not 0.0 <= float(value) <= 1.0:
            raise ValueError(f"expert_weight must be in [0, 1], got {value}.")
        self.mixture_expert_weight.fill_(float(value))

    def without_expert(self) -> MixturePolicy:
        """Drop the expert and renormalise (§3.4's returned policy ``h~_N``); returns self."""
        self.expert_weight = 0.0
        return self

    def component_probabilities(self) -> tuple[float, np.ndarray]:
        """``(expert_weight, weights * (1 - expert_weight))``: the collection probabilities."""
        return self.expert_weight, self.weights * (1.0 - self.expert_weight)

    # ------------------------------------------------------------------ draws
    @contextlib.contextmanager
    def seeded_draws(self, seed: int | None) -> Iterator[None]:
        """Draw components from a generator seeded with ``seed`` inside the block only.

        The round evaluator uses it so that a mixture is scored on the same component draws
        every round (its own generator, and so later predictions, are left as they were).
        """
        saved = self._rng
        self._rng = np.random.default_rng(seed)
        try:
            yield
        finally:
            self._rng = saved

    def reseed(self, seed: int | None) -> None:
        """Restart the generator of the draws from ``seed``."""
        self.seed = seed
        self._rng = np.random.default_rng(seed)

    def _draw_learned(self, n: int) -> np.ndarray:
        if not self.n_components:
            raise RuntimeError(
                "The mixture has no learned component to predict with: add one with "
                "add_component() or mix_in() first (the expert is drawn by the trainer)."
            )
        return self._rng.choice(self.n_components, size=n, p=self.weights).astype(np.int64)

    def draw_components(self, n: int, rng: np.random.Generator | None = None) -> np.ndarray:
        """Draw ``n`` component indices with the expert included: -1 means "the expert".

        Args:
            n: Number of draws (e.g. one per env).
            rng: The generator; default the mixture's own.

        Returns:
            An int64 array of ``n`` indices in ``[-1, n_components)``.
        """
        rng = self._rng if rng is None else rng
        expert, learned = self.component_probabilities()
        if expert < 1.0 and not self.n_components:
            raise RuntimeError(
                f"The mixture has no learned component but expert_weight={expert} < 1: set "
                "expert_weight=1 or add a component first."
            )
        p = np.concatenate([[expert], learned])
        return rng.choice(p.size, size=n, p=p / p.sum()).astype(np.int64) - 1

    def components_for(self, uniforms: np.ndarray) -> np.ndarray:
        """The component indices (-1: the expert) that uniform draws in [0, 1) select.

        The inverse-CDF form of :meth:`draw_components`, for callers that draw one number per
        env from that env's own stream (:class:`~dagger_gym.trainers.collectors.draws.EnvDraws`).
        """
        expert, learned = self.component_probabilities()
        if expert < 1.0 and not self.n_components:
            raise RuntimeError(
                f"The mixture has no learned component but expert_weight={expert} < 1: set "
                "expert_weight=1 or add a component first."
            )
        p = np.concatenate([[expert], learned])
        edges = np.cumsum(p / p.sum())
        picked = np.searchsorted(edges, np.asarray(uniforms), side="right")
        return np.minimum(picked, p.size - 1).astype(np.int64) - 1

    # ------------------------------------------------------------------ prediction
    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Act with a drawn learned component per env (the mixture without the expert).

        In ``"episode"`` mode the returned state is ``(indices,)``, the component of each env:
        pass it back with ``episode_start`` (as ``evaluate_policy`` does) to keep it until the
        episode ends. In ``"step"`` mode ``state`` is returned unchanged.
        """
        self.set_training_mode(False)
        obs, vectorized = self.obs_to_tensor(observation)
        n = batch_size(obs)
        if self.draw == "step":
            indices = self._draw_learned(n)
        else:
            carried = state_array(state, n, "component index")
            if carried is None:
                indices = self._draw_learned(n)
            else:
                if np.any(carried < 0) or np.any(carried >= self.n_components):
                    raise ValueError(
                        f"state holds component indices {carried} outside [0, "
                        f"{self.n_components}): use predict_components() for draws with "
                        "the expert (-1)."
                    )
                starts = episode_starts(episode_start, n)
                if starts.any():
                    carried[starts] = self._draw_learned(int(starts.sum()))
                indices = carried
            state = (indices.copy(),)
        actions = self._actions(obs, indices, deterministic)
        return (actions if vectorized else actions.squeeze(axis=0)), state

    def predict_components(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        indices: np.ndarray,
        deterministic: bool = False,
    ) -> np.ndarray:
        """Actions of the given components, one index per env (from :meth:`draw_components`).

        Rows with index -1 (the expert) are filled with 0: the trainer replaces them with the
        expert's actions. Returns a batch even for a single observation.
        """
        self.set_training_mode(False)
        obs, _ = self.obs_to_tensor(observation)
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        if indices.shape != (batch_size(obs),) or np.any(
            (indices < -1) | (indices >= self.n_components)
        ):
            raise ValueError(
                f"indices must hold one value in [-1, {self.n_components}) per env, got {indices}."
            )
        return self._actions(obs, indices, deterministic)

    def _actions(self, obs: PyTorchObs, indices: np.ndarray, deterministic: bool) -> np.ndarray:
        self.last_indices = indices.copy()
        return component_actions(self.components, obs, indices, deterministic, self.action_space)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> torch.Tensor:
        """Per-step draw on a tensor batch (``"step"`` mode only; no gradient flows)."""
        if self.draw != "step":
            raise TypeError(
                "A per-episode mixture needs the episode state: call predict(obs, state, "
                "episode_start) instead of _predict()."
            )
        indices = self._draw_learned(batch_size(observation))
        return torch.as_tensor(self._actions(observation, indices, deterministic))

    def imitation_loss(self, *args: Any, **kwargs: Any) -> torch.Tensor:
        """Not defined (nor ``get_distribution``): the mixture is not trained directly."""
        raise TypeError(
            "A MixturePolicy is not trained directly: train a component policy (with its own "
            "optimizer) and add it with add_component() or mix_in()."
        )

    cost_sensitive_loss = imitation_loss
    get_distribution = imitation_loss

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {
            "observation_space": self.observation_space,
            "action_space": self.action_space,
            "lr_schedule": self._dummy_schedule,
            "component_specs": copy.deepcopy(self.component_specs),
            "weights": self.weights.tolist(),
            "expert_weight": self.expert_weight,
            "draw": self.draw,
            "seed": self.seed,
        }
