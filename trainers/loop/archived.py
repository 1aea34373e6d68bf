"""Rounds of a reduction that is not an SB3 model: SB3's logger, ``learn`` and a pickle-free file.

:class:`ArchivedAlgorithm` is :class:`~dagger_gym.trainers.loop.rounds.RoundAlgorithm` without
SB3's ``BaseAlgorithm`` (the predictor is a controller solved from a learned model, or an
inference machine's classifier, not a torch policy with an optimizer), plus what such trainers
share: SB3's logger, ``learn`` with SB3's signature (a callback ``callback(trainer,
round_stats)``, a progress bar over the budget), one random stream per round (seeded by the
run's seed and the round, so that a resumed run collects what the uninterrupted one would), and
the pickle-free archive (:mod:`~dagger_gym.trainers.files.archive`) that ``save``, ``load``,
checkpoints and ``resume`` use. A subclass supplies the reduction's pieces (collect, update,
solve, evaluate), its dataset's file (``save_dataset``, ``load_dataset``) and its part of the
model file: :meth:`_config`, :meth:`_sections` and :meth:`_from_archive`. The
system-identification trainers (:class:`~dagger_gym.trainers.sysid.base.ModelBasedAlgorithm`)
and :class:`~dagger_gym.trainers.StructuredDAgger` are its subclasses.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO, TypeVar

import numpy as np
from stable_baselines3.common.logger import Logger, configure

from dagger_gym.trainers.files.archive import Sections, read_archive, write_archive
from dagger_gym.trainers.files.checkpoint import check_checkpoint_dir
from dagger_gym.trainers.files.errors import ModelFileError
from dagger_gym.trainers.loop.best import BestRound
from dagger_gym.trainers.loop.rounds import RoundAlgorithm, check_budget
from dagger_gym.trainers.loop.seeds import collection_seed

__all__ = ["ArchivedAlgorithm", "RoundCallback"]

SelfArchived = TypeVar("SelfArchived", bound="ArchivedAlgorithm")

RoundCallback = Callable[[Any, dict[str, float]], "bool | None"]
"""``callback(trainer, round_stats)`` after each round; False stops."""


class ArchivedAlgorithm(RoundAlgorithm):
    """Rounds of a reduction with SB3's logger and a pickle-free file (module docstring).

    The subclass's constructor calls :meth:`_init_archived` and sets ``env`` and ``dataset``.
    """

    env: Any

    def _init_archived(
        self,
        return_best: bool,
        checkpoint_dir: str | os.PathLike[str] | None,
        verbose: int,
        seed: int | None,
    ) -> None:
        self._init_rounds(return_best, checkpoint_dir)
        self.verbose = verbose
        self.seed = seed
        self._collection_seed = collection_seed(seed)
        self._logger: Logger | None = None
        self.ep_info_buffer: list[dict[str, float]] = []  # read by log_round; no Monitor here
        self.num_timesteps = 0

    @staticmethod
    def wrap_training_env(env: Any, expert: Any = None) -> Any:
        """No wrapper: the trainer reads the env (its expert, targets, costs) itself."""
        return env

    # ------------------------------------------------------------------ logging
    @property
    def logger(self) -> Logger:
        """SB3's logger (stdout with ``verbose=1``, else silent until :meth:`set_logger`)."""
        if self._logger is None:
            self._logger = configure(None, ["stdout"] if self.verbose >= 1 else [])
        return self._logger

    def set_logger(self, logger: Logger) -> None:
        """Log to ``logger`` (e.g. ``stable_baselines3.common.logger.configure(folder, ...)``)."""
        self._logger = logger

    def _round_generator(self) -> np.random.Generator:
        """This round's random stream: the same for a round however the run was interrupted."""
        return np.random.default_rng([self._collection_seed, self._round])

    # ------------------------------------------------------------------ learn
    def learn(
        self: SelfArchived,
        total_timesteps: int,
        callback: RoundCallback | None = None,
        log_interval: int = 1,
        tb_log_name: str = "run",
        reset_num_timesteps: bool = False,
        progress_bar: bool = False,
    ) -> SelfArchived:
        """Run rounds until ``total_timesteps`` more have been collected (the trainer's unit).

        The counters, the data and the model carry over between calls (and across
        ``resume``): every call adds ``total_timesteps`` to the run.

        Args:
            total_timesteps: Transitions to collect, or the trainer's own unit (the last round
                may be short).
            callback: Called as ``callback(trainer, round_stats)`` after each round; ``False``
                stops.
            log_interval: Rounds between logger dumps.
            tb_log_name: Accepted for SB3's signature (give a TensorBoard logger with
                :meth:`set_logger`).
            reset_num_timesteps: Accepted for SB3's signature; the run always continues.
            progress_bar: Show a progress bar over the budget (tqdm).

        Returns:
            self.
        """
        total = check_budget(total_timesteps)
        self._check_ready()
        target = self.num_timesteps + total
        bar = _progress_bar(total) if progress_bar else None
        start = self.num_timesteps

        def round_done(stats: dict[str, float]) -> bool:
            if bar is not None:
                bar.update(self.num_timesteps - start - bar.n)
            return callback is None or callback(self, stats) is not False

        try:
            self._run_rounds(target, log_interval, round_done)
        finally:
            if bar is not None:
                bar.close()
        return self

    def _check_ready(self) -> None:
        if self.env is None:
            raise ValueError(
                f"{type(self).__name__} has no env to collect from: pass env= to the "
                f"constructor, or to {type(self).__name__}.load(path, env=...) or resume(...)."
            )

    # ------------------------------------------------------------------ files
    def _config(self) -> dict[str, Any]:
        """The trainer's settings, as JSON (what :meth:`_from_archive` rebuilds it from)."""
        raise NotImplementedError

    def _sections(self) -> Sections:
        """The trainer's arrays: its model, current and best predictor, and what else it keeps."""
        raise NotImplementedError

    @classmethod
    def _from_archive(
        cls: type[SelfArchived],
        config: dict[str, Any],
        sections: Sections,
        env: Any,
        **kwargs: Any,
    ) -> SelfArchived:
        """A trainer rebuilt from its file (the loop's state is restored by :meth:`load`)."""
        raise NotImplementedError

    def _best_from_archive(self, sections: Sections) -> Any:
        """The best round's snapshot from the file's sections (None if it holds none)."""
        return None

    def save(self, path: str | os.PathLike[str] | BinaryIO) -> Path | None:
        """Write the settings, the loop's state, the round history and the arrays (no pickle).

        Returns:
            The path written (None when given an open file).
        """
        config = {
            "algorithm": type(self).__name__,
            **self._config(),
            "seed": self.seed,
            "return_best": self.return_best,
            "collection_seed": self._collection_seed,
            "round": self._round,
            "num_timesteps": self.num_timesteps,
            "best_round": self.best.round,
            "best_score": self.best.score,
            "round_history": self.round_history,
        }
        return write_archive(path, config, self._sections())

    @classmethod
    def load(
        cls: type[SelfArchived],
        path: str | os.PathLike[str],
        env: Any = None,
        checkpoint_dir: str | os.PathLike[str] | None = None,
        **kwargs: Any,
    ) -> SelfArchived:
        """A trainer saved with :meth:`save`; with ``env`` it can go on learning.

        A loaded trainer writes no checkpoints unless ``checkpoint_dir`` is given (it never
        writes into the folder of the run it came from).

        Raises:
            ModelFileError: For a damaged file, another trainer's file, or a file that is not
                a saved trainer, naming what it holds and what to do.
        """
        check_checkpoint_dir(checkpoint_dir)
        config, sections = read_archive(path, cls.__name__)
        saved = config.get("algorithm")
        if saved != cls.__name__:
            raise ModelFileError(
                str(path),
                f"{path} holds a {saved}, not a {cls.__name__}: load it with {saved}.load(...).",
            )
        try:
            trainer = cls._from_archive(config, sections, env, **kwargs)
            trainer._round = int(config["round"])
            trainer.num_timesteps = int(config["num_timesteps"])
            trainer.round_history = list(config["round_history"])
            if "collection_seed" in config:
                trainer._collection_seed = int(config["collection_seed"])
            trainer.best = BestRound(
                int(config.get("best_round", 0)),
                float(config.get("best_score", -np.inf)),
                trainer._best_from_archive(sections),
            )
        except (KeyError, TypeError, ValueError, IndexError) as error:
            if isinstance(error, ModelFileError):
                raise
            raise ModelFileError(
                str(path),
                f"{path} is a {cls.__name__} file with a damaged or missing part "
                f"({type(error).__name__}: {error}). Save the trainer again, or use an earlier "
                "copy.",
            ) from None
        trainer.checkpoint_dir = None if checkpoint_dir is None else str(checkpoint_dir)
        return trainer


def _progress_bar(total: int) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="steps")
