"""ThriftyDAgger (Hoque, Balakrishna, Novoseller, et al., CoRL 2021)."""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.info_keys import TASK_METRICS_KEY
from dagger_gym.trainers.gated.base import GatedDAgger
from dagger_gym.trainers.gated.ensembles import EnsembleTrainer
from dagger_gym.trainers.gated.models import BinaryMLP, flat_observations, risk_targets
from dagger_gym.trainers.imitation.accounting import action_discrepancy
from dagger_gym.trainers.loop.protocol import CollectedStep

__all__ = ["ThriftyDAgger"]

_MAX_CRITIC_ROWS = 50_000
"""The critic learns from the newest steps, at most this many."""
_CALIBRATION_ROWS = 4_000
"""Visited states a round keeps to calibrate the thresholds on."""
_TRACKING_RATE = 1.0
"""The step of the thresholds' quantile tracking, on their log, per unit of rate error."""


class ThriftyDAgger(EnsembleTrainer, GatedDAgger):  # type: ignore[misc]
    """ThriftyDAgger: ask for help where the state is novel or the task is at risk.

    Novelty is the disagreement of a bootstrapped ensemble of policies
    (:meth:`~dagger_gym.policies.ensemble.EnsemblePolicy.disagreement`); risk is a critic's
    probability of a failure ahead if the learner's action is taken (one minus Hoque et al.'s
    Q-function of task success). The expert takes over where novelty exceeds delta_h or risk
    exceeds beta_h (the reason is logged, and shown in a human's window), and hands back once
    the learner's action is within ``hand_back`` of its own and the risk is below beta_h again.
    Only the states the expert controlled enter D; the critic learns from every step, the
    learner's included.

    The critic is fitted by regression on Monte-Carlo targets, ``gamma ** k`` for a failure
    k steps ahead in the same episode (0 if none follows), rather than Hoque et al.'s TD
    backups: the same fixed point for the behaviour that collected the data, and no bootstrapped
    target to diverge. A failure is a step whose ``info[failure_key]`` is true (the kart's
    ``"fell"``, the forest's ``"collided"``) or an episode that ends without success
    (``info["is_success"]`` or ``task_metrics["success"]`` false, as on Fetch).

    The thresholds come from the user's budget of ``interventions_per_round`` = N, as in Hoque
    et al. (who set them from a target fraction of states): after each round's update, the
    round's visited states are scored by the refitted ensemble and critic, and delta_h and
    beta_h are set to the quantiles at which N of the learner's steps of a round would ask
    (each gate half of them; the whole share goes to novelty until a failure has been seen).
    Round 1's states are the expert's demonstrations, so the first thresholds say "more novel
    than all but a few demonstrated states". During a round the thresholds follow the
    quantiles of the learner's own steps (quantile tracking: each driving step moves a
    threshold's log by (fired - rate), where the rate is paced, the interventions left over
    the steps left, never below the calibrated share), until the round's N interventions are
    open.
    The gate opens at most N interventions a
    round (the expert's demonstrations of round 1 are not the gate's): the realised count is
    in the log (``dagger/interventions``), with ``dagger/gate_fired``, the learner's steps
    where the gate would have fired without the cap. Numbers given as ``novelty_threshold``
    and ``risk_threshold`` fix the thresholds instead (no calibration).

    Args:
        policy: The members' policy (``"MlpPolicy"``, ``"MultiInputPolicy"``, ``"CnnPolicy"``).
        env: An env id, a Gymnasium env or a VecEnv.
        expert: The expert (default: the one dagger-gym ships for the task).
        n_members: Members of the ensemble.
        novelty_threshold: A fixed delta_h on the disagreement (None: calibrated).
        risk_threshold: A fixed beta_h on the probability of a failure ahead (None:
            calibrated).
        interventions_per_round: The budget N (default: one per 100 steps of a round).
        failure_key: The info key of a failure step (None: only unsuccessful episodes).
        gamma: How far ahead a failure counts for the risk.
        critic_steps: Adam steps of the critic's refit per round.
        **kwargs: See :class:`~dagger_gym.trainers.gated.base.GatedDAgger`.

    Example:
        >>> from dagger_gym.trainers import ThriftyDAgger
        >>> model = ThriftyDAgger("MlpPolicy", "CartPole-v1", steps_per_round=500).learn(2_000)
    """

    gate_reasons = ("novelty", "risk")

    def __init__(
        self,
        policy: Any,
        env: Any,
        expert: Any = None,
        n_members: int = 5,
        novelty_threshold: float | None = None,
        risk_threshold: float | None = None,
        interventions_per_round: int | None = None,
        failure_key: str | None = None,
        gamma: float = 0.9,
        critic_steps: int = 500,
        **kwargs: Any,
    ) -> None:
        policy = self._ensemble_init(type(self), policy, kwargs, n_members)
        if interventions_per_round is not None and (
            isinstance(interventions_per_round, bool)
            or not isinstance(interventions_per_round, int)
            or interventions_per_round < 1
        ):
            raise ValueError(
                f"interventions_per_round must be a whole number >= 1 (or None: one per 100 "
                f"steps of a round), got {interventions_per_round!r}."
            )
        if not 0.0 <= gamma < 1.0:
            raise ValueError(f"gamma must be in [0, 1), got {gamma}.")
        self.n_members = n_members
        self.fixed_thresholds = (novelty_threshold, risk_threshold)
        self.novelty_threshold = np.inf if novelty_threshold is None else float(novelty_threshold)
        self.risk_threshold = np.inf if risk_threshold is None else float(risk_threshold)
        self.interventions_per_round = interventions_per_round
        self.failure_key = failure_key
        self.gamma = float(gamma)
        self.critic_steps = int(critic_steps)
        self._critic: BinaryMLP | None = None
        self._critic_x: list[np.ndarray] = []
        self._critic_y: list[np.ndarray] = []
        self._pending: list[list[tuple[np.ndarray, bool]]] = []
        self._acted: np.ndarray | None = None
        self._visited: list[Any] = []
        self._visited_rows = 0
        self._fired = 0
        self._round_steps = 0
        self._flat_memo: tuple[Any, np.ndarray] | None = None
        self._risk_memo: tuple[Any, np.ndarray, np.ndarray] | None = None
        self._share = np.inf
        """The fraction of the learner's steps the gate should ask at (set by calibration)."""
        super().__init__(policy, env, expert, **kwargs)

    def _excluded_save_params(self) -> list[str]:
        names = ["_critic", "_critic_x", "_critic_y", "_pending", "_acted", "_visited", "_fired"]
        names += ["_share", "_round_steps", "_flat_memo", "_risk_memo", "_visited_rows"]
        return [*super()._excluded_save_params(), *names]

    @property
    def budget_per_round(self) -> int:
        """N: the interventions a round may open (``interventions_per_round`` or its default)."""
        if self.interventions_per_round is not None:
            return self.interventions_per_round
        return max(1, self.steps_per_round // 100)

    # ------------------------------------------------------------------ the gate
    def _features(self, obs: Any, actions: np.ndarray) -> np.ndarray:
        memo = self._flat_memo  # a step flattens its observations once (gate, hand-back, data)
        if memo is None or memo[0] is not obs:
            memo = self._flat_memo = (obs, flat_observations(self.observation_space, obs))
        flat = memo[1]
        return np.concatenate([flat, np.asarray(actions, np.float32).reshape(len(flat), -1)], 1)

    def _risk(self, obs: Any, actions: np.ndarray) -> np.ndarray:
        if self._critic is None:
            return np.zeros(len(actions))
        memo = self._risk_memo  # the gate and the hand-back ask for the same step's risk
        if memo is not None and memo[0] is obs and memo[1] is actions:
            return memo[2]
        risk = self._critic.probability(self._features(obs, actions))
        self._risk_memo = (obs, actions, risk)
        return risk

    def _gate(self, obs: Any, learner: np.ndarray) -> dict[str, np.ndarray]:
        novelty, risk = self._novelty(obs), self._risk(obs, learner)
        reasons = {"novelty": novelty > self.novelty_threshold, "risk": risk > self.risk_threshold}
        driving = ~self._in_control_now()
        fired = (reasons["novelty"] | reasons["risk"]) & driving
        self._fired += int(fired.sum())
        if self.query_account.interventions < self.budget_per_round:
            self._track(reasons, driving)
        return reasons

    def _track(self, reasons: dict[str, np.ndarray], driving: np.ndarray) -> None:
        """Move the calibrated thresholds toward the quantiles of the learner's own steps.

        One step of quantile tracking per driving step (on the log of the threshold: the scores
        span orders of magnitude), so that the gate asks N times a round even where the
        learner's states are less novel than the last round's (it improved) or more.
        """
        self._round_steps += len(driving)
        if not driving.any() or not np.isfinite(self._share):
            return
        # Paced: the interventions left over the steps left (a round behind its budget asks
        # more readily, one ahead less), never below the calibrated share.
        left = self.budget_per_round - self.query_account.interventions
        steps_left = max(self.steps_per_round - self._round_steps, 1)
        share = min(max(left / steps_left, self._share), 1.0)
        fixed_novelty, fixed_risk = self.fixed_thresholds
        gates = [("novelty", fixed_novelty is None), ("risk", fixed_risk is None)]
        tracked = [name for name, free in gates if free and np.isfinite(self._threshold(name))]
        for name in tracked:
            rate = share / len(tracked)
            error = float(np.mean(reasons[name][driving])) - rate
            value = self._threshold(name) * float(np.exp(_TRACKING_RATE * error))
            setattr(self, f"{name}_threshold", value)

    def _threshold(self, name: str) -> float:
        return float(getattr(self, f"{name}_threshold"))

    def _allowed_starts(self, starts: np.ndarray) -> np.ndarray:
        starts = super()._allowed_starts(starts)
        left = max(self.budget_per_round - self.query_account.interventions, 0)
        allowed = starts.copy()
        allowed[np.flatnonzero(starts)[left:]] = False
        return allowed

    def _in_control_now(self) -> np.ndarray:
        collector = self._local_collector()
        if self._in_control is None or len(self._in_control) != collector.n_envs:
            return np.zeros(collector.n_envs, dtype=bool)
        return self._in_control & (collector.episode_steps > 0)

    def _hand_back(self, obs: Any, labels: np.ndarray, learner: np.ndarray) -> np.ndarray:
        close = action_discrepancy(self.action_space, labels, learner) <= (self.hand_back or 0.0)
        return close & (self._risk(obs, learner) <= self.risk_threshold)

    # ------------------------------------------------------------------ the critic's data
    def _behaviour_actions(self, obs: Any, labels: Any) -> tuple[np.ndarray, np.ndarray]:
        actions, from_expert = super()._behaviour_actions(obs, labels)
        self._acted = self._features(obs, actions)
        if self._visited_rows < _CALIBRATION_ROWS:
            self._visited.append(_copy_rows(obs))
            self._visited_rows += _rows(obs)
        return actions, from_expert

    def _observe_step(self, step: CollectedStep) -> None:
        if self._acted is None:
            return
        features, self._acted = self._acted, None
        if len(self._pending) != len(features):
            self._pending = [[] for _ in range(len(features))]
        for index, info in enumerate(step.infos):
            done = bool(step.dones[index])
            self._pending[index].append((features[index], self._failed(info, done)))
            if done:
                self._close_episode(index)

    def _failed(self, info: dict[str, Any], done: bool) -> bool:
        if self.failure_key is not None and info.get(self.failure_key):
            return True
        if not done:
            return False
        success = info.get("is_success", info.get(TASK_METRICS_KEY, {}).get("success"))
        return success is not None and not success

    def _close_episode(self, index: int) -> None:
        steps, self._pending[index] = self._pending[index], []
        self._critic_x.append(np.stack([features for features, _ in steps]))
        self._critic_y.append(risk_targets(np.array([failed for _, failed in steps]), self.gamma))

    def _fit_gate(self, new_indices: np.ndarray) -> dict[str, float]:
        stats: dict[str, float] = {"gate_fired": float(self._fired)}
        self._fired = self._round_steps = 0
        if self._critic_x:
            x, y = np.concatenate(self._critic_x), np.concatenate(self._critic_y)
            x, y = x[-_MAX_CRITIC_ROWS:], y[-_MAX_CRITIC_ROWS:]
            self._critic_x, self._critic_y = [x], [y]
            if y.max() > 0:  # a failure has been seen: the risk is worth learning
                if self._critic is None:
                    seed = 0 if self.seed is None else self.seed
                    self._critic = BinaryMLP(x.shape[1], seed=seed)
                stats["critic_loss"] = self._critic.fit(x, y, self.critic_steps)
                self._risk_memo = None
            stats["failure_rate"] = float(np.mean(y == 1.0))
        self._calibrate()
        stats["novelty_threshold"] = self.novelty_threshold
        stats["risk_threshold"] = self.risk_threshold
        return stats

    def _calibrate(self) -> None:
        """Thresholds at which the round's states would ask N times in a learner's round."""
        visited, self._visited, self._visited_rows = self._visited, [], 0
        if not visited or all(value is not None for value in self.fixed_thresholds):
            return
        obs = _join_rows(visited)
        account = self.query_account
        budget = self.budget_per_round
        length = (
            1.0
            if self.expert_drives_round or not account.interventions
            else (account.labels / account.interventions)
        )
        driving = max(self.steps_per_round - budget * length, budget)
        share = self._share = min(budget / driving, 1.0)
        fixed_novelty, fixed_risk = self.fixed_thresholds
        if self._critic is not None and fixed_risk is None:
            share /= 2.0
            risk = self._risk(obs, self._learner_actions(obs))
            self._step_learner_actions = None
            self.risk_threshold = float(np.quantile(risk, 1.0 - share))
        if fixed_novelty is None:
            self.novelty_threshold = float(np.quantile(self._novelty(obs), 1.0 - share))


def _rows(obs: Any) -> int:
    return len(next(iter(obs.values()))) if isinstance(obs, dict) else len(obs)


def _copy_rows(obs: Any) -> Any:
    if isinstance(obs, dict):
        return {key: np.array(value) for key, value in obs.items()}
    return np.array(obs)


def _join_rows(batches: list[Any]) -> Any:
    if isinstance(batches[0], dict):
        return {key: np.concatenate([b[key] for b in batches]) for key in batches[0]}
    return np.concatenate(batches)
