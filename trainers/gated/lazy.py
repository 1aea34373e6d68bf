"""LazyDAgger (Hoque, Balakrishna, Putterman, et al., CASE 2021)."""

from __future__ import annotations

from typing import Any

from dagger_gym.trainers.gated.safe import SafeDAgger

__all__ = ["LazyDAgger"]


class LazyDAgger(SafeDAgger):
    """LazyDAgger: SafeDAgger's classifier opens an intervention, agreement closes it.

    The expert takes over where the discrepancy classifier's P(error) exceeds
    ``safety_threshold`` (tau_sup) and keeps control until the learner's action is within
    ``hand_back`` of its own (tau_auto < the disagreement threshold: the hysteresis that makes
    interventions few and long, Hoque et al.'s point, since each context switch costs the
    person more than a label). Every state the expert controlled is labelled and aggregated.
    Hoque et al. also inject noise into the expert's actions during interventions; that is
    left out here (the expert's actions are executed as labelled).

    Args:
        policy: ``"MlpPolicy"``, ``"MultiInputPolicy"``, ``"CnnPolicy"`` or a policy class.
        env: An env id, a Gymnasium env or a VecEnv.
        expert: The expert (default: the one dagger-gym ships for the task).
        hand_back: tau_auto (default 0.1, in half-ranges of a Box; 0 for discrete actions:
            control returns once the actions are equal).
        **kwargs: See :class:`~dagger_gym.trainers.gated.safe.SafeDAgger`.

    Example:
        >>> from dagger_gym.trainers import LazyDAgger
        >>> model = LazyDAgger("MlpPolicy", "CartPole-v1", steps_per_round=500).learn(2_000)
    """

    def __init__(
        self, policy: Any, env: Any, expert: Any = None, hand_back: float = 0.1, **kwargs: Any
    ) -> None:
        super().__init__(policy, env, expert, hand_back=hand_back, **kwargs)
