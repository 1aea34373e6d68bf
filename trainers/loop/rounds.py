"""The one round loop of the reduction, shared by every trainer of the library.

The reference's thesis is a single reduction: run the current predictor, collect what it
meets, aggregate, let a no-regret online learner pick the next predictor, keep the best
(Algorithm 4.1 for imitation, 4.2 for structured prediction, 4.4 and 5.1 for system
identification). :class:`RoundAlgorithm` owns what every instance does the same way:

- ``learn``'s budget (``num_timesteps`` counts env steps or transitions collected) and the
  round counter;
- a round: :meth:`~RoundAlgorithm._collect_round` (what the current predictor meets, returned as
  rows: :class:`~dagger_gym.trainers.loop.protocol.CollectedRound`), aggregation into D
  (here, and only here), :meth:`~RoundAlgorithm._update` (the online learner's step),
  :meth:`~RoundAlgorithm._solve` (model-based reductions: the controller in the model),
  evaluation with best-round tracking (:class:`~dagger_gym.trainers.loop.best.BestRound`), the
  round's statistics, SB3's logger, and a checkpoint of D and the model;
- ``resume(folder, env, ...)``: the last complete round of a checkpoint folder.

An algorithm supplies the pieces, named for what they are in the reference, and its file
format (``save``, ``load``, ``save_dataset``, ``load_dataset``); docs/adding-an-algorithm.md
lists them. :class:`~dagger_gym.trainers.ImitationAlgorithm` is this loop on SB3's
``BaseAlgorithm``; the system-identification trainers and structured prediction's DAgger use
it through :class:`~dagger_gym.trainers.loop.archived.ArchivedAlgorithm` (SB3's logger and
``learn`` without ``BaseAlgorithm``, and a pickle-free file).
"""

from __future__ import annotations

import os
import time
from typing import Any, ClassVar, TypeVar

import numpy as np

from dagger_gym.trainers.files.checkpoint import (
    check_checkpoint_dir,
    checkpoint_files,
    remove_stale_temporaries,
    write_checkpoint,
)
from dagger_gym.trainers.loop.best import SCORE_KEY, BestRound
from dagger_gym.trainers.loop.protocol import CollectedRound
from dagger_gym.trainers.loop.round_log import log_round

__all__ = ["RoundAlgorithm", "check_budget"]

SelfRounds = TypeVar("SelfRounds", bound="RoundAlgorithm")


def check_budget(total_timesteps: Any) -> int:
    """``learn``'s budget as an int >= 1 (``1e5``, as SB3 users write it, is accepted).

    Raises:
        TypeError: For a value that is not a whole number.
        ValueError: For a budget below 1.
    """
    if isinstance(total_timesteps, float) and total_timesteps.is_integer():
        total_timesteps = int(total_timesteps)
    if isinstance(total_timesteps, bool) or not isinstance(total_timesteps, int | np.integer):
        raise TypeError(f"total_timesteps must be an integer, got {total_timesteps!r}.")
    if total_timesteps < 1:
        raise ValueError(f"total_timesteps must be at least 1, got {total_timesteps}.")
    return int(total_timesteps)


class RoundAlgorithm:
    """Rounds of the reduction: collect, aggregate, update, (solve,) evaluate, log, checkpoint.

    A subclass calls :meth:`_init_rounds` in its constructor and implements
    :meth:`_collect_round`, :meth:`_update`, :meth:`_evaluate` (or returns None from it),
    :meth:`_snapshot_policy` / :meth:`_restore_policy`, and its file format: ``save(path or
    file)``, ``save_dataset(path)``, ``load_dataset(path)`` (rows past the trainer's last round
    dropped) and the classmethod ``load(path, env=None, checkpoint_dir=None, **kwargs)``, which
    :meth:`resume` and the checkpoints call. Its ``dataset`` has ``add_round(rows, round)``.
    """

    log_prefix: ClassVar[str] = "round"
    """Namespace of the round metrics in the logger (``dagger/round``, ``sysid/round``...)."""
    learning_curve_metric: ClassVar[str] = "eval/mean_reward"
    """The logger key ``dagger-gym train`` plots against the data collected."""
    keeps_empty_rounds: ClassVar[bool] = False
    """Whether a round that kept no row is still a round (updated, evaluated, logged): a
    robot-gated learner that asked nothing has still driven; other reductions stop there."""
    takes_policy: ClassVar[bool] = True
    """Whether the constructor's first argument is the policy (or model class), SB3's
    ``PPO(policy, env)``; False: it starts with the env (how the run builder calls it)."""

    num_timesteps: int
    dataset: Any
    logger: Any
    ep_info_buffer: Any

    def _init_rounds(
        self, return_best: bool, checkpoint_dir: str | os.PathLike[str] | None
    ) -> None:
        """The loop's state: no round yet, no best, the checkpoint folder checked."""
        self.return_best = bool(return_best)
        self.checkpoint_dir = check_checkpoint_dir(checkpoint_dir)
        self._round = 0
        self.round_history: list[dict[str, float]] = []
        self.best = BestRound()

    @property
    def best_round(self) -> int:
        """The best evaluated round so far (0: none)."""
        return self.best.round

    # ------------------------------------------------------------------ the pieces
    def _collect_round(self, target: int) -> CollectedRound:
        """Run the current predictor and return what it met (the loop aggregates it).

        Counts the env steps it takes into ``num_timesteps`` and stops at ``target``.
        """
        raise NotImplementedError

    def _aggregate(self, collected: CollectedRound) -> np.ndarray:
        """D <- D U D_i: append the round's rows; returns their indices in D."""
        start = len(self.dataset)
        if collected.rows is not None:
            self.dataset.add_round(collected.rows, self._round)
        return np.arange(start, len(self.dataset))

    def _update(self, new_indices: np.ndarray) -> dict[str, float]:
        """The online learner's step on D (the new rows are ``new_indices``); its statistics."""
        raise NotImplementedError

    def _solve(self) -> dict[str, float]:
        """Model-based reductions: solve the controller in the updated model (default: none)."""
        return {}

    def _evaluate(self) -> dict[str, float] | None:
        """Test the round's predictor; None when evaluation is off (the last one is returned).

        The statistics use ``eval_`` keys and include :data:`SCORE_KEY` (higher is better).
        """
        raise NotImplementedError

    def _round_stats(self, collected: CollectedRound) -> dict[str, float]:
        """The algorithm's counters of the round (labels, fractions, failures)."""
        return {}

    def _snapshot_policy(self) -> Any:
        """A copy of the current predictor, kept if the round turns out the best."""
        raise NotImplementedError

    def _restore_policy(self, snapshot: Any) -> None:
        """Make ``snapshot`` the current predictor again."""
        raise NotImplementedError

    def _finished(self) -> bool:
        """Whether the algorithm has no round left to run (forward training's last block)."""
        return False

    def _budget_exhausted(self) -> bool:
        """Whether the run's label budget is spent (no round may ask the expert again)."""
        return False

    # ------------------------------------------------------------------ the loop
    def _run_rounds(self, target: int, log_interval: int, round_done: Any = None) -> None:
        """Run rounds until ``num_timesteps`` reaches ``target``, then keep the best round.

        Args:
            target: The budget, in ``num_timesteps``.
            log_interval: Rounds between logger dumps.
            round_done: Called with each round's statistics; False stops.
        """
        while self.num_timesteps < target and not self._finished():
            if self._budget_exhausted():
                break  # the run's label budget is spent
            stats = self._run_round(target, log_interval)
            if stats is None or (round_done is not None and round_done(stats) is False):
                break
        if self.return_best:
            self.best.restore(self._restore_policy)

    def _run_round(self, target: int, log_interval: int) -> dict[str, float] | None:
        """One round; None if it was stopped (its rows, real labels, are kept in D)."""
        self._round += 1
        tic = time.perf_counter()
        collected = self._collect_round(target)
        collect_time = time.perf_counter() - tic
        new_indices = self._aggregate(collected)
        empty = not len(new_indices) and (
            not self.keeps_empty_rounds or collected.steps_collected == 0
        )
        if not collected.completed or empty:
            return None  # stopped by a callback, or the budget ran out before any row
        return self._finish_round(new_indices, collected, log_interval, collect_time)

    def _finish_round(
        self,
        new_indices: np.ndarray,
        collected: CollectedRound,
        log_interval: int,
        collect_time: float = 0.0,
    ) -> dict[str, float]:
        """Update, solve, evaluate, log and checkpoint a round whose rows are in D."""
        tic = time.perf_counter()
        stats = self._update(new_indices)
        stats.update(self._solve())
        update_time = time.perf_counter() - tic
        tic = time.perf_counter()
        stats.update(self._evaluate_round())
        eval_time = time.perf_counter() - tic
        stats.update({"round": self._round, **self._round_stats(collected)})
        stats.update(collected.extras)
        stats.update(
            {
                "collect_time": collect_time,
                "update_time": update_time,
                "eval_time": eval_time,
                "timesteps": self.num_timesteps,
            }
        )
        self.round_history.append(stats)
        log_round(self, stats, log_interval)
        if self.checkpoint_dir is not None:
            write_checkpoint(self, self.checkpoint_dir)
        return stats

    def _evaluate_round(self) -> dict[str, float]:
        """Evaluate the round's predictor and keep it if it is the best so far."""
        stats = self._evaluate()
        if stats is None:
            self.best.forget()
            return {}
        self.best.consider(self._round, stats[SCORE_KEY], self._snapshot_policy)
        return stats

    # ------------------------------------------------------------------ files
    @classmethod
    def resume(
        cls: type[SelfRounds],
        folder: str | os.PathLike[str],
        env: Any = None,
        **kwargs: Any,
    ) -> SelfRounds:
        """Continue a run from its ``checkpoint_dir``: the last complete round is kept.

        The run goes on writing into the folder it is resumed from (a copied or moved folder
        resumes into itself), or into ``checkpoint_dir=other`` given here. Every row of every
        complete round is kept, and none twice: a dataset written one round ahead of the
        model (a run killed between the two files) is cut back to the model's round.

        Args:
            folder: The folder given as ``checkpoint_dir`` to the run.
            env: The training env or its id (an env is never saved in a file).
            **kwargs: Passed to :meth:`load` (``expert=``; ``checkpoint_dir=`` redirects later
                rounds).

        Returns:
            The trainer; ``learn(n)`` (imitation: ``learn(n, reset_num_timesteps=False)``)
            goes on for ``n`` more steps.

        Raises:
            NothingToResumeError: If the folder holds no complete round.
        """
        model_path, dataset_path = checkpoint_files(folder)
        remove_stale_temporaries(folder)
        kwargs.setdefault("checkpoint_dir", folder)
        model = cls.load(model_path, env=env, **kwargs)
        if dataset_path is not None:
            model.load_dataset(dataset_path)
        return model
