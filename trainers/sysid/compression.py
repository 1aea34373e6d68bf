"""Model compression by DAgger (reference §5.4): an LQR-solvable model of a known simulator.

When the system's model is known but too complex to plan in, reference §5.4 uses DAgger to
identify, among models that are efficient to solve, one that predicts well where the current
controllers go: "a new iterative LQR scheme that has performance guarantees". Here the known
model is the simulator itself (the env), the efficient class is the time-varying linear model
(:class:`~dagger_gym.sysid.TimeVaryingLinearModel`, Follow-the-Regularized-Leader per step),
and the solver is TVLQR along the task's target. Where iLQR linearises the simulator about one
trajectory (finite differences, noise-free) and trusts that linearisation, each round here
runs the current controller on the simulator, noise and all, aggregates the transitions with
every earlier round's and refits: the model is scored on the distribution the controllers
actually meet (the reduction's online loss, logged), and the best round's controller is
returned.

:class:`DAggerModelCompression` starts where iLQR is started: from the task's first target
control held open loop (exploration ``"u"``, with ``control_noise``), for the first round.
Every later round's transitions come from the newest controller, with N(0,
``control_noise``^2) added to its controls so that the fit stays excited (``policy_fraction``
of them; the rest from the first round's distribution, 0 by default: that open-loop data lies
where no controller flies). No expert is used. Simulator evaluations are the transitions
collected (``num_timesteps``; the test episodes, as the reference's, are not counted).
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from dagger_gym.trainers.sysid.algorithms import SysIDAlgorithm

__all__ = ["DAggerModelCompression"]


class DAggerModelCompression(SysIDAlgorithm):
    """DAgger for model compression (reference §5.4): TVLQR in a model fitted where it flies.

    Takes :class:`~dagger_gym.trainers.sysid.algorithms.SysIDAlgorithm`'s arguments (the model
    class first, ``"TimeVaryingLinearModel"`` by default), and:

    Args:
        model_class: The model class (a time-varying linear model by default).
        env: The simulator: an env id or a Gymnasium env (a control task).
        exploration: The first round's distribution (default ``"u"``, the held control).
        control_noise: Standard deviation of the noise added to every control while
            collecting (the first round's held control and the controllers' alike).
        policy_fraction: The share of each round after the first collected with the newest
            controller (the rest with the first round's held control).
        exploration_kwargs: Arguments of ``exploration`` (``noise_std`` defaults to
            ``control_noise``).
        **kwargs: As :class:`~dagger_gym.trainers.sysid.algorithms.SysIDAlgorithm`'s.

    Example:
        >>> from dagger_gym.trainers import DAggerModelCompression
        >>> model = DAggerModelCompression(
        ...     env="DaggerGym/HelicopterFunnel-v0", env_kwargs={"revolution_time": 10.0}
        ... )
        >>> model.learn(16_000)  # doctest: +SKIP
    """

    default_exploration: ClassVar[str] = "u"

    def __init__(
        self,
        model_class: Any = "TimeVaryingLinearModel",
        env: Any = None,
        exploration: Any = None,
        *,
        control_noise: float = 0.1,
        policy_fraction: float = 1.0,
        exploration_kwargs: dict[str, Any] | None = None,
        **kwargs: Any,
    ) -> None:
        if not (
            isinstance(control_noise, int | float)
            and np.isfinite(control_noise)
            and control_noise >= 0
        ):
            raise ValueError(f"control_noise must be a number >= 0, got {control_noise!r}.")
        if not (isinstance(policy_fraction, int | float) and 0 <= policy_fraction <= 1):
            raise ValueError(f"policy_fraction must be in [0, 1], got {policy_fraction!r}.")
        exploration_kwargs = dict(exploration_kwargs or {})
        exploration_kwargs.setdefault("noise_std", float(control_noise))
        super().__init__(
            model_class, env, exploration, exploration_kwargs=exploration_kwargs, **kwargs
        )
        self.control_noise = float(control_noise)
        self.policy_fraction = float(policy_fraction)

    def _plan(self, size: int) -> tuple[int, int]:
        from_policy = round(self.policy_fraction * size)
        return size - from_policy, from_policy

    def _act_policy(
        self, env: gym.Env[Any, Any], obs: np.ndarray, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        action = super()._act_policy(env, obs, t, rng)
        return action + self.control_noise * rng.standard_normal(action.shape)

    def _config(self) -> dict[str, Any]:
        return {
            **super()._config(),
            "control_noise": self.control_noise,
            "policy_fraction": self.policy_fraction,
        }

    @classmethod
    def _from_archive(
        cls,
        config: dict[str, Any],
        sections: Any,
        env: Any,
        **kwargs: Any,
    ) -> DAggerModelCompression:
        kwargs.setdefault("control_noise", config["control_noise"])
        kwargs.setdefault("policy_fraction", config["policy_fraction"])
        trainer = super()._from_archive(config, sections, env, **kwargs)
        assert isinstance(trainer, DAggerModelCompression)
        return trainer
