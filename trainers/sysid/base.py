"""The round loop for model-based reductions (system identification, §4.3 and §5.1).

:class:`ModelBasedAlgorithm` is :class:`~dagger_gym.trainers.loop.archived.ArchivedAlgorithm`
(the round loop with SB3's logger, ``learn`` and a pickle-free file) whose aggregated dataset
is :class:`~dagger_gym.sysid.Transitions`: its file, and the warm start a new trainer takes
from one. A subclass supplies the reduction's pieces (collect, update, solve, evaluate) and its
part of the file: :meth:`_config`, :meth:`_sections` and :meth:`_from_archive`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import ClassVar

from dagger_gym.sysid import Transitions
from dagger_gym.trainers.loop.archived import ArchivedAlgorithm

__all__ = ["ModelBasedAlgorithm"]


class ModelBasedAlgorithm(ArchivedAlgorithm):
    """Rounds of a model-based reduction; D is :class:`~dagger_gym.sysid.Transitions`.

    The subclass's constructor calls :meth:`_init_archived` and sets ``env`` and ``dataset``.
    """

    log_prefix: ClassVar[str] = "sysid"
    dataset: Transitions

    def save_dataset(self, path: str | os.PathLike[str]) -> Path:
        """Write the aggregated transitions (``.npz``, atomically)."""
        return self.dataset.save(path)

    def load_dataset(self, path: str | os.PathLike[str]) -> Transitions:
        """Make the transitions in ``path`` this trainer's D.

        A trainer that has run rounds (a loaded one, as ``resume`` loads it) drops the rows of
        rounds after its last one (a run killed between its two files). A trainer that has run
        no round takes the file as a warm start: every row is kept, as round 0, and its model
        learns from them at once (:meth:`_learn_prior`), so the first round's controller is
        planned in a model of the loaded data.

        Raises:
            ValueError: For a file of other dimensions than this trainer's model.
        """
        dataset = Transitions.load(path)
        expected = (self.dataset.states.shape[1], self.dataset.controls.shape[1])
        found = (dataset.states.shape[1], dataset.controls.shape[1])
        if found != expected:
            raise ValueError(
                f"{path} holds transitions of (state, control) dimensions {found}; this "
                f"{type(self).__name__} learns {expected}: pass the dataset of this task."
            )
        if self._round == 0:
            dataset.rounds[:] = 0
            self.dataset = dataset
            if len(dataset):
                self._learn_prior()
        else:
            self.dataset = dataset.select(dataset.rounds <= self._round)
        return self.dataset

    def _learn_prior(self) -> None:
        """Fit the model to D loaded before the first round (a warm start)."""
        raise NotImplementedError
