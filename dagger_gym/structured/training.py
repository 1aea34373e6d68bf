"""The graphs a machine is trained on, its scores, and training by back-propagation.

DAgger (Algorithm 4.2) is a reduction on the library's one round loop:
:class:`dagger_gym.trainers.StructuredDAgger` takes the :class:`GraphSplits` defined here.
:func:`train_backprop` is the alternative the reference compares it with: it minimises the
cross-entropy of the final marginals through the unrolled passes (BPIM-B), from the
classifier's current weights: from scratch, or from DAgger's solution (BPIM-DB).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from dagger_gym.structured.graph import Graph
from dagger_gym.structured.inference import GraphTensors, InferenceMachine, input_size
from dagger_gym.structured.metrics import scores

__all__ = ["GraphSplits", "TrainingResult", "evaluate", "train_backprop"]


@dataclass
class TrainingResult:
    """What a training run did: one row per iteration (or evaluation), and the row kept."""

    history: list[dict[str, float]] = field(default_factory=list)
    best: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0


def evaluate(machine: InferenceMachine, graphs: Sequence[Graph]) -> dict[str, float]:
    """:func:`~dagger_gym.structured.metrics.scores` of the machine's predictions on ``graphs``."""
    truth = [_labels(g) for g in graphs]
    return scores([machine.predict(g) for g in graphs], truth, machine.n_classes)


def _labels(graph: Graph) -> np.ndarray:
    if graph.labels is None:
        raise ValueError("scoring and training need labelled graphs (Graph(labels=...)).")
    return graph.labels


def _check_graphs(machine: InferenceMachine, graphs: Sequence[Graph], what: str) -> None:
    if not graphs:
        raise ValueError(f"{what} is empty: give at least one labelled graph.")
    widths = {g.features.shape[1] for g in graphs}
    if len(widths) != 1:
        raise ValueError(f"{what} mix feature widths {sorted(widths)}: featurise them alike.")
    for g in graphs:
        _labels(g)
        if g.n_classes != machine.n_classes or g.n_edge_types != machine.n_edge_types:
            raise ValueError(
                f"a graph of {what} has {g.n_classes} classes and {g.n_edge_types} edge types; "
                f"the machine has {machine.n_classes} and {machine.n_edge_types}."
            )
    width = input_size(widths.pop(), machine.n_classes, machine.n_edge_types)
    if width != machine.n_inputs:
        raise ValueError(
            f"the graphs of {what} make inputs of width {width} (features and messages); the "
            f"machine's classifier takes {machine.n_inputs}: build it with input_size(...)."
        )


@dataclass
class GraphSplits:
    """The labelled graphs a machine is trained on and the ones that pick the best round.

    What :class:`~dagger_gym.trainers.StructuredDAgger` takes as its ``env``.
    """

    train: list[Graph]
    val: list[Graph]

    def check_fits(self, machine: InferenceMachine) -> None:
        """A ValueError naming the problem if these graphs do not fit ``machine``."""
        _check_graphs(machine, self.train, "train")
        _check_graphs(machine, self.val, "val")


def train_backprop(
    machine: InferenceMachine,
    train_graphs: Sequence[Graph],
    val_graphs: Sequence[Graph],
    n_steps: int = 300,
    learning_rate: float = 1e-2,
    eval_every: int = 50,
    metric: str = "macro_f1",
    seed: int = 0,
) -> TrainingResult:
    """Back-propagation through the unrolled inference (BPIM-B; from DAgger's weights: BPIM-DB).

    Each step is one Adam step on the mean cross-entropy of one training graph's predicted
    marginals (the graphs taken in a shuffled cycle), differentiated through every pass; the
    classifier's own regulariser (if any) is added. The weights are evaluated every
    ``eval_every`` steps and the best on the validation graphs are kept, as DAgger keeps its
    best iteration.

    Args:
        machine: The machine, trained in place from its classifier's current weights.
        train_graphs: Labelled training graphs.
        val_graphs: Labelled graphs that choose the kept weights.
        n_steps: Adam steps.
        learning_rate: Adam's step size.
        eval_every: Steps between validations.
        metric: The validation score that picks the kept weights.
        seed: Seed of the graph order.

    Returns:
        One row per validation: ``step``, ``train_loss`` (mean over the steps since the last
        row) and ``val_<score>``; ``best`` is the row kept.
    """
    _check_graphs(machine, train_graphs, "train_graphs")
    _check_graphs(machine, val_graphs, "val_graphs")
    tic = time.perf_counter()
    rng = np.random.default_rng(seed)
    classifier = machine.classifier
    optimizer = torch.optim.Adam(classifier.parameters(), lr=learning_rate)
    tensors = [GraphTensors.of(g) for g in train_graphs]
    targets = [torch.from_numpy(_labels(g)) for g in train_graphs]
    result = TrainingResult()

    def validate(step: int, losses: list[float]) -> None:
        row: dict[str, Any] = {"step": step, "train_loss": float(np.mean(losses or [np.nan]))}
        row.update({f"val_{k}": v for k, v in evaluate(machine, val_graphs).items()})
        result.history.append(row)
        if not result.best or row[f"val_{metric}"] > result.best[f"val_{metric}"]:
            result.best = row
            best_state[0] = copy.deepcopy(classifier.state_dict())

    best_state = [copy.deepcopy(classifier.state_dict())]
    validate(0, [])
    order: list[int] = []
    losses: list[float] = []
    for step in range(1, n_steps + 1):
        if not order:
            order = list(rng.permutation(len(tensors)))
        k = order.pop()
        classifier.train(True)
        marginals = machine.predict_marginals(tensors[k])
        loss = torch.nn.functional.nll_loss(torch.log(marginals.clamp_min(1e-8)), targets[k])
        regulariser = getattr(classifier, "regulariser", None)
        objective = loss + regulariser() if callable(regulariser) else loss
        optimizer.zero_grad(set_to_none=True)
        objective.backward()
        optimizer.step()
        losses.append(float(loss.detach()))
        if step % eval_every == 0 or step == n_steps:
            validate(step, losses)
            losses = []
    classifier.load_state_dict(best_state[0])
    result.seconds = time.perf_counter() - tic
    return result
