"""DAgger for structured prediction (reference Algorithm 4.2) on the one round loop.

:class:`StructuredDAgger` trains an inference machine's classifier
(:class:`~dagger_gym.structured.InferenceMachine`): a round runs inference with the current
classifier h_(n-1) on every training graph and keeps the inputs it met, each with its ideal
marginal (the true class) as target; the loop aggregates them into D; the online learner picks
h_n from D (any of the project's learners: exact Follow-the-Leader for the logistic classifier,
Theorem 4.3's setting); the validation graphs score h_n and the best round is kept. Round 1
starts from the ideal marginals: h_0 returns the truth, so its inputs are those of an ideal
classifier. Logging, the best round, checkpoints, ``save``/``load`` and ``resume`` are the
loop's (:class:`~dagger_gym.trainers.loop.archived.ArchivedAlgorithm`), as for the
system-identification trainers.

The budget is counted in rounds: one "timestep" is one inference over the training graphs, so
``learn(8)`` is Algorithm 4.2 with N = 8. The graphs play the env's part: pass a
:class:`~dagger_gym.structured.GraphSplits` (training and validation graphs) as ``env`` (they
are never saved with the model; give them again to ``load`` or ``resume``).
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
import torch

from dagger_gym.data import AggregatedDataset
from dagger_gym.learners import LEARNERS, OnlineLearner, make_learner
from dagger_gym.policies import LinearPolicy
from dagger_gym.structured import (
    GraphSplits,
    InferenceMachine,
    MLPClassifier,
    default_learner,
    evaluate,
    make_classifier,
)
from dagger_gym.trainers.files.archive import Sections
from dagger_gym.trainers.imitation.regret import online_update
from dagger_gym.trainers.loop.archived import ArchivedAlgorithm
from dagger_gym.trainers.loop.best import SCORE_KEY
from dagger_gym.trainers.loop.protocol import CollectedRound

__all__ = ["StructuredDAgger"]

METRICS = ("accuracy", "macro_f1", "micro_f1", "graph_micro_f1")
"""Validation scores a round logs (``eval/<name>``) and may be chosen by."""


def _classifier_kind(classifier: torch.nn.Module) -> str:
    if isinstance(classifier, LinearPolicy):
        return "linear"
    if isinstance(classifier, MLPClassifier):
        return "mlp"
    raise TypeError(
        f"StructuredDAgger saves classifiers made by dagger_gym.structured.make_classifier "
        f"(a logistic LinearPolicy or an MLPClassifier), not a {type(classifier).__name__}."
    )


class StructuredDAgger(ArchivedAlgorithm):
    """DAgger for structured prediction: Algorithm 4.2 on an inference machine.

    Args:
        machine: The inference machine; its classifier is trained in place (a classifier of
            :func:`~dagger_gym.structured.make_classifier` for ``save`` and checkpoints).
        env: The training and validation graphs (:class:`~dagger_gym.structured.GraphSplits`).
        learner: An online learner, or a name of :data:`~dagger_gym.learners.LEARNERS`
            (default: exact FTL for a linear classifier, warm-started FTL for an MLP).
        learner_kwargs: Its constructor arguments, with a name.
        rows_per_pass: Inputs kept per graph, pass and kind (marginal, BP message), drawn at
            random; None keeps all.
        metric: The validation score that picks the best round (one of ``METRICS``).
        return_best: Keep the best round's classifier at the end of ``learn``.
        checkpoint_dir: Write the model and D there after every round (``resume`` reads it).
        verbose: 1 logs each round to stdout.
        seed: Seed of the row sampling and the learner's minibatches.

    Raises:
        ValueError: For graphs that do not fit the machine, an unknown metric or learner.
    """

    log_prefix: ClassVar[str] = "structured"
    dataset: AggregatedDataset
    learning_curve_metric: ClassVar[str] = "eval/macro_f1"
    takes_policy: ClassVar[bool] = False

    def __init__(
        self,
        machine: InferenceMachine,
        env: GraphSplits | None = None,
        learner: OnlineLearner | str | None = None,
        learner_kwargs: dict[str, Any] | None = None,
        rows_per_pass: int | None = 4000,
        metric: str = "macro_f1",
        return_best: bool = True,
        checkpoint_dir: str | os.PathLike[str] | None = None,
        verbose: int = 0,
        seed: int | None = None,
    ) -> None:
        if metric not in METRICS:
            raise ValueError(f"metric must be one of {METRICS}, got {metric!r}.")
        if rows_per_pass is not None and rows_per_pass < 1:
            raise ValueError(
                f"rows_per_pass must be a positive count or None, got {rows_per_pass}."
            )
        self._init_archived(return_best, checkpoint_dir, verbose, seed)
        self.machine = machine
        self.env = env
        self.rows_per_pass = rows_per_pass
        self.metric = metric
        if env is not None:
            env.check_fits(machine)
        self.learner = self._make_learner(learner, learner_kwargs or {})
        self.learner.setup(
            machine.classifier, getattr(machine.classifier, "optimizer", None), "cpu", seed=seed
        )
        self._online_losses: list[float] = []
        self.dataset = AggregatedDataset(
            self._input_space(), gym.spaces.Discrete(machine.n_classes)
        )

    def _make_learner(self, learner: OnlineLearner | str | None, kwargs: dict[str, Any]) -> Any:
        if learner is not None:
            return make_learner(learner, **kwargs)  # an instance, or a name with its kwargs
        if kwargs:
            raise ValueError("learner_kwargs need a learner name (learner='warm_ftl', ...).")
        return default_learner(self.machine.classifier)

    def _input_space(self) -> gym.spaces.Box:
        width = self.machine.n_inputs
        return gym.spaces.Box(-np.inf, np.inf, (width,), np.float32)

    # ------------------------------------------------------------------ the reduction
    def _collect_round(self, target: int) -> CollectedRound:
        """Inference with h_(n-1) on every training graph; the inputs met, with their truth."""
        assert self.env is not None
        rng = self._round_generator()
        start: Literal["ideal", "uniform"] = "ideal" if self._round == 1 else "uniform"
        rows, targets, graphs = [], [], []
        for number, graph in enumerate(self.env.train):
            for inputs in self.machine.met_inputs(graph, start, self.rows_per_pass, rng):
                rows.append(inputs.rows)
                targets.append(inputs.targets)
                graphs.append(np.full(len(inputs.rows), number, np.int64))
        observations = np.concatenate(rows)
        self.num_timesteps += 1
        return CollectedRound(
            {
                "observations": observations,
                "actions": np.concatenate(targets),
                "episodes": np.concatenate(graphs),
                "steps": np.arange(len(observations)),
            },
            completed=True,
            steps_collected=1,
            extras={"rows": float(len(observations))},
        )

    def _update(self, new_indices: np.ndarray) -> dict[str, float]:
        """The learner's step on D, with the round's online loss, stability and regret."""
        return online_update(
            self.learner, self.dataset, new_indices, self._round, self._online_losses
        )

    def _evaluate(self) -> dict[str, float]:
        """Scores of h_n's inference on the validation graphs (``eval_<score>``)."""
        assert self.env is not None
        result = evaluate(self.machine, self.env.val)
        stats = {f"eval_{key}": result[key] for key in METRICS}
        stats[SCORE_KEY] = result[self.metric]  # what the best round is chosen by
        return stats

    def _snapshot_policy(self) -> Any:
        return copy.deepcopy(self.machine.classifier.state_dict())

    def _restore_policy(self, snapshot: Any) -> None:
        self.machine.classifier.load_state_dict(snapshot)

    # ------------------------------------------------------------------ files
    def _config(self) -> dict[str, Any]:
        classifier = self.machine.classifier
        return {
            "machine": {
                **self.machine.hyperparameters(),
                "n_classes": self.machine.n_classes,
                "n_edge_types": self.machine.n_edge_types,
            },
            "classifier": {
                "kind": _classifier_kind(classifier),
                "n_inputs": self.machine.n_inputs,
                "l2": float(getattr(classifier, "l2", 1e-4)),
            },
            "learner": self.learner.state_for_saving(),
            "rows_per_pass": self.rows_per_pass,
            "metric": self.metric,
            "verbose": self.verbose,
        }

    def _sections(self) -> Sections:
        def arrays(state: dict[str, torch.Tensor]) -> dict[str, np.ndarray]:
            return {key: value.detach().cpu().numpy() for key, value in state.items()}

        sections = {"policy": arrays(self.machine.classifier.state_dict())}
        if self.best.snapshot is not None:
            sections["best_policy"] = arrays(self.best.snapshot)
        return sections

    @classmethod
    def _from_archive(
        cls, config: dict[str, Any], sections: Sections, env: Any, **kwargs: Any
    ) -> StructuredDAgger:
        machine_config = dict(config["machine"])
        described = config["classifier"]
        n_classes = int(machine_config.pop("n_classes"))
        n_edge_types = int(machine_config.pop("n_edge_types"))
        classifier = make_classifier(
            described["kind"], int(described["n_inputs"]), n_classes, l2=described["l2"]
        )
        classifier.load_state_dict(_tensors(sections["policy"]))
        machine = InferenceMachine(classifier, n_classes, n_edge_types, **machine_config)
        learner_state = dict(config["learner"])
        by_class = {learner.__name__: name for name, learner in LEARNERS.items()}
        name = by_class[learner_state.pop("class")]
        trainer = cls(
            machine,
            env,
            learner=name,
            learner_kwargs=learner_state,
            rows_per_pass=config["rows_per_pass"],
            metric=config["metric"],
            return_best=bool(config["return_best"]),
            verbose=int(kwargs.pop("verbose", config.get("verbose", 0))),
            seed=config["seed"],
        )
        return trainer

    def _best_from_archive(self, sections: Sections) -> Any:
        return _tensors(sections["best_policy"]) if "best_policy" in sections else None

    def save_dataset(self, path: str | os.PathLike[str]) -> Path:
        """Write D, the aggregated inputs and their targets (``.npz``, atomically)."""
        return self.dataset.save(path)

    def load_dataset(self, path: str | os.PathLike[str]) -> AggregatedDataset:
        """Make the inputs in ``path`` this trainer's D.

        A trainer that has run rounds drops the rows of later rounds (a run killed between its
        two files); a new one keeps every row as round 0, which the first update trains on with
        round 1's ideal-marginal inputs (a warm start).

        Raises:
            ValueError: For inputs of another width than this machine's.
        """
        dataset = AggregatedDataset.load(path)
        width = dataset.observation_space.shape
        if width != (self.machine.n_inputs,):
            raise ValueError(
                f"{path} holds inputs of shape {width}; this machine's are "
                f"({self.machine.n_inputs},): pass the dataset of this machine and graphs."
            )
        if self._round == 0:
            dataset.rounds[:] = 0
        else:
            dataset.truncate_to_round(self._round)
        self.dataset = dataset
        return dataset


def _tensors(arrays: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    return {key: torch.from_numpy(np.array(value)) for key, value in arrays.items()}
