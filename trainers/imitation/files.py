"""The imitation trainers' files: the aggregated dataset and ``load`` with the env prepared.

The model zip is SB3's, written and read without pickle
(:mod:`dagger_gym.trainers.files.serialization`); the dataset is an
:class:`~dagger_gym.data.AggregatedDataset` archive. :meth:`ImitationFiles.load_dataset` drops
the rows of rounds after the trainer's last complete round (a run killed between writing its
dataset and its model), so the dataset and the round counter agree after ``resume``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, TypeVar

import torch
from stable_baselines3.common.type_aliases import GymEnv

from dagger_gym.data import AggregatedDataset
from dagger_gym.data import check_compatible as check_dataset_fits
from dagger_gym.experts import Expert
from dagger_gym.policies import is_composite
from dagger_gym.trainers.files.checkpoint import check_checkpoint_dir
from dagger_gym.trainers.imitation.accounting import QueryAccount
from dagger_gym.trainers.imitation.arguments import check_collector
from dagger_gym.trainers.imitation.training_env import prepare_training_env
from dagger_gym.trainers.loop.best import BestRound

__all__ = ["ImitationFiles", "check_compatible"]

SelfTrainer = TypeVar("SelfTrainer", bound="ImitationFiles")


def check_compatible(dataset: AggregatedDataset, expected: AggregatedDataset, path: Any) -> None:
    """Refuse a dataset of another task, or without the cost vectors this trainer needs."""
    check_dataset_fits(
        dataset,
        expected.observation_space,
        expected.action_space,
        n_costs=expected.n_costs,
        source=f"The dataset {path}",
    )


class ImitationFiles:
    """The imitation trainers' files: the dataset, and ``load`` with env preparation.

    A mixin of :class:`~dagger_gym.trainers.ImitationAlgorithm` (which provides the attributes
    it uses). The model zip itself is :class:`~dagger_gym.trainers.files.serialization.
    SafeSerialization`'s; checkpoints and ``resume`` are the round loop's.
    """

    dataset: AggregatedDataset | None
    best: BestRound
    policy: Any
    _round: int
    _next_episode: int
    checkpoint_dir: str | None
    expert: Any

    def save_dataset(self, path: str | os.PathLike[str]) -> Path:
        """Write the aggregated dataset (atomically) next to the model."""
        if self.dataset is None:
            raise ValueError("This trainer has no dataset yet: it is built by the constructor.")
        return self.dataset.save(path)

    def load_dataset(self, path: str | os.PathLike[str]) -> AggregatedDataset:
        """Read a dataset saved by :meth:`save_dataset` and make it this trainer's D.

        The dataset must be of this task (same spaces, cost vectors where this trainer uses
        them). What happens to its rows depends on the trainer:

        - A trainer that has run rounds (a loaded model, as ``resume`` loads it) takes the
          file as its own D: rows of rounds after its last completed round (a run killed
          between writing the dataset and the model) are dropped, so the dataset and the
          round counter agree.
        - A trainer that has run no round yet takes the file as a warm start (earlier data,
          or demonstrations): every row is kept, as round 0, before the first round's data.
          Round 1 is then the first round of this trainer's schedule, and every update that
          reads all of D (the default ``warm_ftl``, ``ftl``, ``ftrl``, ``convex_ftl``) trains
          on the loaded rows too. A trainer whose updates read only the new round's data
          (``ogd``, ``hedge``, ``convex_ftl`` with ``fit_on="round"``, forward training)
          refuses the file, since its rows would never be used. To continue the run that
          wrote the file, use ``resume`` instead.

        Raises:
            ValueError: For a warm start this trainer's updates would ignore.
        """
        expected = self._make_dataset()
        dataset = AggregatedDataset.load(path, self.observation_space, self.action_space)
        check_compatible(dataset, expected, path)
        if self._round == 0:
            refusal = self._warm_start_refusal()
            if refusal is not None and len(dataset):
                raise ValueError(
                    f"{type(self).__name__} would never use the {len(dataset)} samples of "
                    f"{path}: {refusal}"
                )
            dataset.rounds[:] = 0  # earlier data: before this trainer's round 1
        else:
            dataset.truncate_to_round(self._round)
        self.dataset = dataset
        if len(dataset):
            self._next_episode = max(self._next_episode, int(dataset.episodes.max()) + 1)
        return dataset

    def _warm_start_refusal(self) -> str | None:
        """Why data loaded before the first round would go unused (None if it is used)."""
        learner = getattr(self, "learner", None)
        if learner is None or learner.reads_all_rounds:
            return None
        return (
            f"its learner ({type(learner).__name__}) trains on each new round's data alone. "
            "Warm-start with a learner that reads all of D (learner='warm_ftl', 'ftl', "
            "'ftrl' or 'convex_ftl'), pretrain with BC(...).fit(dataset), or continue the run "
            "that wrote the file with resume(folder)."
        )

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfTrainer],
        path: str | os.PathLike[str],
        env: GymEnv | str | None = None,
        device: torch.device | str = "auto",
        expert: Expert | Any = None,
        checkpoint_dir: str | os.PathLike[str] | None = None,
        **kwargs: Any,
    ) -> SelfTrainer:
        """Load a model saved with ``save`` (without unpickling: see :mod:`.serialization`).

        The env (an id, a Gymnasium env or a VecEnv) is prepared as the constructor does, so
        that every trainer's wrappers (labelling, state cloning) are there. A loaded model
        writes no checkpoints unless ``checkpoint_dir`` is given: it never writes into the
        folder of the run it came from.

        Args:
            path: The ``.zip`` file.
            env: The training env, needed to ``learn`` (not to ``predict``).
            device: Torch device.
            expert: The expert (experts are not saved with a model; default: the shipped one).
            checkpoint_dir: Where later rounds are checkpointed (default: nowhere).
            **kwargs: ``n_envs`` (copies of an env given by id), ``trust_pickle``,
                ``collector`` (``"local"`` or ``"ray"``: where the loaded run collects), and
                attributes to override, as in SB3.

        Returns:
            The trainer.
        """
        check_checkpoint_dir(checkpoint_dir)
        if "collector" in kwargs:  # the constructor's name; the attribute is collector_type
            kwargs["collector_type"] = kwargs.pop("collector")
            check_collector(  # the name, and whether this trainer can collect on Ray
                cls,
                kwargs["collector_type"],
                n_envs=1,
                num_workers=None,
                envs_per_worker=None,
                round_ends="steps",
            )
        n_envs = int(kwargs.pop("n_envs", 1))
        venv, resolved = prepare_training_env(env, expert, cls.wrap_training_env, n_envs)
        model = super().load(path, env=venv, device=device, **kwargs)  # type: ignore[misc]
        model.expert = resolved if resolved is not None else expert
        model.checkpoint_dir = None if checkpoint_dir is None else str(checkpoint_dir)
        _restore_best(model)
        _restore_account(model)
        return model

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),  # type: ignore[misc]
            "expert",
            "dataset",
            "learner",
            "collector",
            "_attached",
            "_evaluator",
            "_callback",
            "best",  # as _best_saved: plain numbers; the snapshot is not kept in the file
            "eval_env_arg",
            "_account",  # as _account_saved: the totals
            "_step_learner_actions",
        ]

    def save(self, path: Any, exclude: Any = None, include: Any = None) -> None:
        """Save as SB3 does (pickle-free), with the best round's number and score."""
        self._best_saved = [self.best.round, self.best.score]
        account = getattr(self, "_account", None)
        self._account_saved = None if account is None else account.state()
        try:
            super().save(path, exclude=exclude, include=include)  # type: ignore[misc]
        finally:
            del self._best_saved, self._account_saved

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return (["policy"] if is_composite(self.policy) else ["policy", "policy.optimizer"]), []


def _restore_account(model: Any) -> None:
    """The account's totals (a label budget goes on from them)."""
    saved = model.__dict__.pop("_account_saved", None)
    model._account = None
    if saved:
        account = model._account = QueryAccount(model.n_envs)
        account.labels_total = int(saved["labels_total"])
        account.interventions_total = int(saved["interventions_total"])


def _restore_best(model: Any) -> None:
    """The best round's number and score from the file (files of 0.1.0 kept them as two keys).

    The best round's weights are not in the file: after ``load``, ``best_round`` is the file's
    until a new round is evaluated, and ``return_best`` chooses among the rounds run since.
    """
    saved = model.__dict__.pop("_best_saved", None)
    old_round = model.__dict__.pop("best_round", None)
    old_score = model.__dict__.pop("best_mean_reward", None)
    if saved is None and old_round is not None:
        saved = [old_round, old_score]
    if saved is not None:
        model.best = BestRound(int(saved[0]), float(saved[1]))
