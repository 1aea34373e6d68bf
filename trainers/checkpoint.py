"""Checkpoints of a run: the aggregated dataset and the model, written after every round.

A run started with ``checkpoint_dir=...`` writes ``dataset.npz`` and then ``model.zip`` there
at the end of every round, each to a unique temporary file in the same folder, flushed and
renamed over the old one, so that a killed run (or a second writer) never leaves a partial
file behind: the folder always holds the last complete round (the dataset may be one round
ahead of the model, and :meth:`~dagger_gym.trainers.ImitationAlgorithm.load_dataset` drops
that round). :func:`checkpoint_files` finds what :meth:`resume` needs and says plainly when a
folder holds nothing to resume.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any, TypeVar

import torch
from stable_baselines3.common.type_aliases import GymEnv

from dagger_gym.data import AggregatedDataset
from dagger_gym.data import check_compatible as check_dataset_fits
from dagger_gym.data.io import fsync_folder, new_file_mode
from dagger_gym.experts import Expert
from dagger_gym.policies import is_composite
from dagger_gym.trainers.arguments import check_collector
from dagger_gym.trainers.training_env import prepare_training_env

__all__ = [
    "DATASET_FILE",
    "MODEL_FILE",
    "Checkpoints",
    "NothingToResumeError",
    "check_checkpoint_dir",
    "checkpoint_files",
    "remove_stale_temporaries",
    "write_checkpoint",
]

MODEL_FILE = "model.zip"
DATASET_FILE = "dataset.npz"
_MODEL_TEMPORARY_PREFIX = ".model."

SelfTrainer = TypeVar("SelfTrainer", bound="Checkpoints")


class NothingToResumeError(FileNotFoundError):
    """A checkpoint folder that holds no complete round."""


def check_checkpoint_dir(path: str | os.PathLike[str] | None) -> str | None:
    """Validate ``checkpoint_dir`` before any data is collected.

    Raises:
        ValueError: If the path exists and is not a folder.
    """
    if path is None:
        return None
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise ValueError(
            f"checkpoint_dir {str(folder)!r} is a file, not a folder: pass a folder to write "
            "dataset.npz and model.zip into (it is created if missing)."
        )
    return str(folder)


def write_checkpoint(model: Any, folder: str | os.PathLike[str]) -> None:
    """Write ``model``'s dataset, then the model, into ``folder`` (each atomically)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    model.save_dataset(folder / DATASET_FILE)
    handle, temporary = tempfile.mkstemp(
        dir=folder, prefix=_MODEL_TEMPORARY_PREFIX, suffix=".tmp.zip"
    )
    os.close(handle)
    try:
        model.save(temporary)
        with open(temporary, "rb") as written:
            os.fsync(written.fileno())
        os.chmod(temporary, new_file_mode())  # mkstemp makes 0600; model.zip is like any file
        os.replace(temporary, folder / MODEL_FILE)
        fsync_folder(folder)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


def checkpoint_files(folder: str | os.PathLike[str]) -> tuple[Path, Path | None]:
    """The model and dataset files of a checkpoint folder.

    Returns:
        ``(model.zip, dataset.npz or None)``; the dataset is None when the run collected nothing
        that was saved (the model alone is resumable: it continues with an empty dataset).

    Raises:
        NothingToResumeError: If the folder does not exist or holds no ``model.zip`` (a run
            stopped before its first round was complete), saying so.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise NothingToResumeError(
            f"Nothing to resume: {str(folder)!r} is not a folder. Pass the checkpoint_dir the "
            "run was started with."
        )
    model_path = folder / MODEL_FILE
    if not model_path.is_file():
        partial = " (it holds a dataset but no model)" if (folder / DATASET_FILE).exists() else ""
        raise NothingToResumeError(
            f"Nothing to resume in {str(folder)!r}: no {MODEL_FILE}{partial}. The run was stopped "
            "before its first round was complete; start it again with the same arguments."
        )
    dataset_path = folder / DATASET_FILE
    return model_path, dataset_path if dataset_path.is_file() else None


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporary files a killed writer left in ``folder``; returns them."""
    removed = []
    for path in Path(folder).glob(f"{_MODEL_TEMPORARY_PREFIX}*.tmp.zip"):
        path.unlink(missing_ok=True)
        removed.append(path)
    for path in Path(folder).glob(".*.tmp*"):
        if path.is_file() and DATASET_FILE.split(".")[0] in path.name:
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


def check_compatible(dataset: AggregatedDataset, expected: AggregatedDataset, path: Any) -> None:
    """Refuse a dataset of another task, or without the cost vectors this trainer needs."""
    check_dataset_fits(
        dataset,
        expected.observation_space,
        expected.action_space,
        n_costs=expected.n_costs,
        source=f"The dataset {path}",
    )


class Checkpoints:
    """Saving and loading of a trainer's dataset, ``load`` with env preparation, and ``resume``.

    A mixin of :class:`~dagger_gym.trainers.ImitationAlgorithm` (which provides the attributes
    it uses); kept here, beside the checkpoint files it reads.
    """

    dataset: AggregatedDataset | None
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
        them). Samples of rounds after this trainer's last completed round (a run killed
        between writing the dataset and the model) are dropped, so the dataset and the round
        counter agree.
        """
        expected = self._make_dataset()
        dataset = AggregatedDataset.load(path, self.observation_space, self.action_space)
        check_compatible(dataset, expected, path)
        dataset.truncate_to_round(self._round)
        self.dataset = dataset
        if len(dataset):
            self._next_episode = max(self._next_episode, int(dataset.episodes.max()) + 1)
        return dataset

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
                num_workers=1,
                envs_per_worker=1,
                round_ends="steps",
            )
        n_envs = int(kwargs.pop("n_envs", 1))
        venv, resolved = prepare_training_env(env, expert, cls.wrap_training_env, n_envs)
        model = super().load(path, env=venv, device=device, **kwargs)  # type: ignore[misc]
        model.expert = resolved if resolved is not None else expert
        model.checkpoint_dir = None if checkpoint_dir is None else str(checkpoint_dir)
        return model

    @classmethod
    def resume(
        cls: type[SelfTrainer],
        folder: str | os.PathLike[str],
        env: GymEnv | str | None = None,
        expert: Expert | Any = None,
        **kwargs: Any,
    ) -> SelfTrainer:
        """Continue a run from its ``checkpoint_dir``: the last complete round is kept.

        The run goes on writing into the folder it is resumed from (a copied or moved folder
        resumes into itself), or into ``checkpoint_dir=other`` given here.

        Args:
            folder: The folder given as ``checkpoint_dir`` to the run.
            env: The training env or its id (the model's saved env is not restored).
            expert: The expert (experts are not saved with a model).
            **kwargs: Passed to :meth:`load` (``checkpoint_dir=`` redirects later rounds).

        Returns:
            The trainer; call ``learn(..., reset_num_timesteps=False)`` to go on.

        Raises:
            NothingToResumeError: If the folder holds no complete round.
        """
        model_path, dataset_path = checkpoint_files(folder)
        remove_stale_temporaries(folder)
        kwargs.setdefault("checkpoint_dir", folder)
        model = cls.load(model_path, env=env, expert=expert, **kwargs)
        if dataset_path is not None:
            model.load_dataset(dataset_path)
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
            "_best_state",
            "eval_env_arg",
        ]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return (["policy"] if is_composite(self.policy) else ["policy", "policy.optimizer"]), []
