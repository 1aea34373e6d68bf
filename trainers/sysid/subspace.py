"""DAgger for subspace identification (Algorithm 5.3) and its batch counterpart (reference §5.2).

The system identification trainers of :mod:`~dagger_gym.trainers.sysid.algorithms` assume the
observation is the state. These learn from histories instead: a
:class:`~dagger_gym.sysid.subspace.SubspaceModel` (a linear information state phi of the last
``past`` observations and actions, chosen by the SVD of the past-future cross-covariance, a
linear model of phi and of the observation) and, each round, LQR in it: a
:class:`~dagger_gym.sysid.subspace.HistoryController`, SB3-style recurrent. The round loop,
budget, best round, checkpoints, ``resume`` and pickle-free files are the system identification
trainers' (the one round loop), and so is the data: transitions of the observation, in the
order collected, from which the model reads each episode's history.

- :class:`DAggerSubspaceID` (Algorithm 5.3): half the round's transitions from the exploration
  distribution over histories (nu: by default the expert with noise in its controls, from the
  task's start), half from running the current controller; round 1 all nu.
- :class:`BatchSubspaceID`: every transition from nu.

Per round the log holds ``sysid/online_loss`` (the model's one-step error of the observation
on the round's new transitions, before it learns from them: the reduction's online loss),
``sysid/latent_dim`` and ``sysid/singular_value_ratio`` (the smallest kept singular value over
the largest, and the first dropped one over the largest as ``sysid/dropped_value_ratio``).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from dagger_gym.sysid.subspace import HistoryController, SubspaceModel
from dagger_gym.trainers.sysid.algorithms import SysIDAlgorithm

__all__ = ["BatchSubspaceID", "DAggerSubspaceID", "SubspaceSysID"]

_MODEL_KWARGS = ("past", "future", "rank_tol", "max_dim", "regularization")


class SubspaceSysID(SysIDAlgorithm):
    """Rounds of subspace identification and LQR in the learned latent model (reference §5.2).

    Takes :class:`~dagger_gym.trainers.sysid.algorithms.SysIDAlgorithm`'s arguments; the model
    is a :class:`~dagger_gym.sysid.subspace.SubspaceModel` (``model_class="SubspaceModel"`` or
    an instance), configured by ``model_kwargs``: ``past`` (3), ``future`` (3), ``rank_tol``
    (1e-2), ``max_dim`` and ``regularization`` (1e-6). The target must be constant (hover).
    """

    default_exploration: ClassVar[str] = "en"
    model: SubspaceModel | None  # type: ignore[assignment]
    policy: HistoryController | None  # type: ignore[assignment]

    def __init__(self, model_class: Any = "SubspaceModel", *args: Any, **kwargs: Any) -> None:
        super().__init__(model_class, *args, **kwargs)

    def _build_model(self, model_class: Any, state_dim: int, seed: int | None) -> SubspaceModel:
        control_dim = self.task.u_ref.shape[1]
        if isinstance(model_class, SubspaceModel):
            if self.model_kwargs:
                raise ValueError("model_kwargs apply to a model class, not to a model instance.")
            if (model_class.obs_dim, model_class.control_dim) != (state_dim, control_dim):
                raise ValueError(
                    f"the subspace model learns observations of {model_class.obs_dim} and "
                    f"actions of {model_class.control_dim}; the env has {state_dim} and "
                    f"{control_dim}."
                )
            return SubspaceModel.from_arrays(model_class.to_arrays())
        if model_class not in ("SubspaceModel", SubspaceModel, "auto"):
            raise ValueError(
                f"{type(self).__name__} learns a SubspaceModel (an information state of the "
                f"history), got model_class={model_class!r}; for a model of the observation "
                "as a state use DAggerSysID."
            )
        unknown = sorted(set(self.model_kwargs) - set(_MODEL_KWARGS))
        if unknown:
            raise ValueError(
                f"unknown model_kwargs {unknown}: a SubspaceModel takes {list(_MODEL_KWARGS)}."
            )
        if not self.task.stationary:
            raise ValueError(
                f"{type(self).__name__} solves a stationary LQR: the task's target must be "
                "constant (DaggerGym/HelicopterHover-v0), and this one moves."
            )
        return SubspaceModel(
            state_dim, control_dim, control_pad=self.task.u_ref[0], **self.model_kwargs
        )

    def _update(self, new_indices: np.ndarray) -> dict[str, float]:
        assert self.model is not None
        new = self.dataset.select(new_indices)
        online_loss = self.model.prediction_error(
            new.states, new.controls, new.next_states, new.steps
        )
        self.model.update(new.states, new.controls, new.next_states, new.steps)
        return {"online_loss": online_loss, **self._subspace_stats()}

    def _subspace_stats(self) -> dict[str, float]:
        assert self.model is not None
        s, n = self.model.singular_values, self.model.latent_dim
        if not len(s) or s[0] <= 0:
            return {"latent_dim": float(n)}
        return {
            "latent_dim": float(n),
            "singular_value_ratio": float(s[n - 1] / s[0]),
            "dropped_value_ratio": float(s[n] / s[0]) if n < len(s) else 0.0,
        }

    def _learn_prior(self) -> None:
        if self.model is None:
            raise ValueError(
                f"{type(self).__name__} has no model yet: pass env= to the constructor before "
                "load_dataset."
            )
        data = self.dataset
        self.model.update(data.states, data.controls, data.next_states, data.steps)

    def _solve(self) -> dict[str, float]:
        """LQR in the latent model (the previous controller if the Riccati equation fails)."""
        assert self.model is not None
        stats: dict[str, float] = {"solver_failed": 0.0}
        try:
            self.policy = self.model.controller(self.task)
        except (np.linalg.LinAlgError, ValueError):
            stats["solver_failed"] = 1.0
            if self.policy is None:
                raise
        self.policies.append(self.policy)  # type: ignore[arg-type]
        return stats

    @classmethod
    def _model_from_arrays(cls, config: dict[str, Any], arrays: dict[str, np.ndarray]) -> Any:
        return SubspaceModel.from_arrays(arrays)

    @staticmethod
    def _controller_from_arrays(arrays: dict[str, np.ndarray]) -> Any:
        return HistoryController.from_arrays(arrays)


class DAggerSubspaceID(SubspaceSysID):
    """DAgger for subspace identification (Algorithm 5.3): half nu, half the controller.

    Example:
        >>> from dagger_gym.trainers import DAggerSubspaceID
        >>> model = DAggerSubspaceID(
        ...     env="DaggerGym/HelicopterHover-v0",
        ...     env_kwargs={"delay": 1, "observe_pending": False},
        ... )
        >>> model.learn(16_000)  # doctest: +SKIP
        >>> action, state = model.predict(obs, state=None, episode_start=[True])  # doctest: +SKIP
    """

    def _plan(self, size: int) -> tuple[int, int]:
        return size - size // 2, size // 2


class BatchSubspaceID(SubspaceSysID):
    """Subspace identification from nu alone: every transition from the exploration."""

    def _plan(self, size: int) -> tuple[int, int]:
        return size, 0
