"""The online-learning accounting of a round: online loss, stability and regret (§3.1, §4.4).

The reduction's guarantees are statements about the online learner: its average regret
(equations 1-3) must vanish, which a *stable* learner achieves (Definition 4.1: consecutive
policies' losses on the same data get close). :func:`online_update` runs the learner's update
and measures both on the round's data, so that a user sees whether the learner is no-regret on
their problem.
"""

from __future__ import annotations

import numpy as np

from dagger_gym.data import AggregatedDataset
from dagger_gym.learners import OnlineLearner

__all__ = ["hindsight_loss", "online_update"]


def online_update(
    learner: OnlineLearner,
    dataset: AggregatedDataset,
    new_indices: np.ndarray,
    round_number: int,
    online_losses: list[float],
) -> dict[str, float]:
    """Score pi_hat_i on D_i, let ``learner`` choose pi_hat_(i+1), and account for it.

    Args:
        learner: The attached online learner.
        dataset: D, including the new round.
        new_indices: D_i.
        round_number: i.
        online_losses: The online losses of earlier rounds; this round's is appended.

    Returns:
        The learner's statistics plus ``online_loss`` (pi_hat_i on D_i, before training on it),
        ``online_stability`` (the weighted mean over D_i of |loss of pi_hat_i - loss of
        pi_hat_(i+1)|, Definition 4.1) and ``regret_estimate`` (the mean online loss minus the
        new policy's loss on every round's data: the empirical average regret of eq. 3).
    """
    weights = dataset.weights[new_indices]
    before = learner.sample_losses(dataset, new_indices)
    online_loss = float(np.average(before, weights=weights))
    online_losses.append(online_loss)
    stats = learner.update(dataset, new_indices, round_number)
    after = learner.sample_losses(dataset, new_indices)
    stats.update(
        {
            "online_loss": online_loss,
            "online_stability": float(np.average(np.abs(before - after), weights=weights)),
            "regret_estimate": float(np.mean(online_losses)) - hindsight_loss(learner, dataset),
        }
    )
    return stats


def hindsight_loss(learner: OnlineLearner, dataset: AggregatedDataset) -> float:
    """Loss of the current policy on every round's data (rounds weighted equally, eq. 2).

    The new policy stands in for the best policy in hindsight, so that ``online loss - this``
    estimates the average regret of equation 3. Rows of round 0 (data loaded before the first
    round: a warm start) had no online loss, so they are left out.
    """
    rounds = dataset.rounds
    played = [r for r in np.unique(rounds) if r > 0]
    losses = [learner.mean_loss(dataset, np.flatnonzero(rounds == r)) for r in played]
    return float(np.nanmean(losses)) if losses else float("nan")
