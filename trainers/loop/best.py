"""Best-round tracking: "return the best pi_hat_i on validation" (Algorithm 4.1's last line).

One implementation for every reduction: the imitation trainers score a round by the learner's
mean evaluation reward, the model-based ones by minus the controller's mean test cost (so that
higher is better everywhere, SB3's convention). What a snapshot is belongs to the trainer (a
copy of the policy's state, a whole mixture, a solved controller); this class only decides.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["SCORE_KEY", "BestRound"]

SCORE_KEY = "eval_mean_reward"
"""The round statistic the best round is chosen by (higher is better)."""


@dataclass
class BestRound:
    """The best evaluated round so far, its score and a snapshot of its predictor."""

    round: int = 0
    """The best round (0: none evaluated yet)."""
    score: float = -math.inf
    """Its score (:data:`SCORE_KEY`)."""
    snapshot: Any = None
    """The predictor of that round, as the trainer's ``_snapshot_policy`` returned it (None
    when unknown, e.g. after loading a file that does not hold it)."""

    def consider(self, round_number: int, score: float, snapshot: Callable[[], Any]) -> bool:
        """Keep this round if it scores higher (or if no snapshot is held); returns whether.

        ``snapshot`` is called only for a kept round, so a round that is not the best costs no
        copy.
        """
        if self.snapshot is not None and not score > self.score:
            return False
        self.round, self.score, self.snapshot = int(round_number), float(score), snapshot()
        return True

    def forget(self) -> None:
        """No evaluation this round: there is no best to return (the last predictor is kept)."""
        self.snapshot = None

    def restore(self, restore: Callable[[Any], None]) -> bool:
        """Hand the best snapshot to ``restore`` (the trainer's); False if there is none."""
        if self.snapshot is None:
            return False
        restore(self.snapshot)
        return True
