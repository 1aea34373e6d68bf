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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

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
    optimizer: Literal["adam", "lbfgs"] = "adam",
) -> TrainingResult:
    """Back-propagation through the unrolled inference (BPIM-B; from DAgger's weights: BPIM-DB).

    The objective is the cross-entropy of the predicted marginals, differentiated through every
    pass, plus the classifier's own regulariser (if any). Two ways to minimise it:

    - ``"adam"`` (stochastic, as the reference's back-propagation): each step is one Adam step
      on one training graph's mean cross-entropy, the graphs taken in a shuffled cycle.
    - ``"lbfgs"`` (full batch): each step is one L-BFGS iteration (strong-Wolfe line search) on
      the mean over every training point. Deterministic, and on a small classifier it reaches a
      far lower loss in the same time; ``learning_rate`` is then L-BFGS's initial step (1.0 is
      its usual value).

    The weights are evaluated every ``eval_every`` steps and the best on the validation graphs
    are kept, as DAgger keeps its best iteration.

    Args:
        machine: The machine, trained in place from its classifier's current weights.
        train_graphs: Labelled training graphs.
        val_graphs: Labelled graphs that choose the kept weights.
        n_steps: Adam steps or L-BFGS iterations.
        learning_rate: Adam's step size, or L-BFGS's initial step.
        eval_every: Steps between validations.
        metric: The validation score that picks the kept weights.
        seed: Seed of the graph order (Adam).
        optimizer: ``"adam"`` or ``"lbfgs"`` (above).

    Returns:
        One row per validation: ``step``, ``train_loss`` (mean over the steps since the last
        row, Adam; the full-batch loss where the row's L-BFGS iterations began) and
        ``val_<score>``; ``best`` is the row kept.

    Raises:
        ValueError: For an unknown optimizer, fewer than one step, or graphs that do not fit.
    """
    if optimizer not in ("adam", "lbfgs"):
        raise ValueError(f"optimizer must be 'adam' or 'lbfgs', got {optimizer!r}.")
    if n_steps < 1 or eval_every < 1:
        raise ValueError(f"n_steps and eval_every must be >= 1, got {n_steps}, {eval_every}.")
    _check_graphs(machine, train_graphs, "train_graphs")
    _check_graphs(machine, val_graphs, "val_graphs")
    tic = time.perf_counter()
    rng = np.random.default_rng(seed)
    classifier = machine.classifier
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
    if optimizer == "lbfgs":
        _lbfgs(machine, tensors, targets, n_steps, learning_rate, eval_every, validate)
        classifier.load_state_dict(best_state[0])
        result.seconds = time.perf_counter() - tic
        return result
    optimizer_ = torch.optim.Adam(classifier.parameters(), lr=learning_rate)
    order: list[int] = []
    losses: list[float] = []
    for step in range(1, n_steps + 1):
        if not order:
            order = list(rng.permutation(len(tensors)))
        k = order.pop()
        classifier.train(True)
        marginals = machine.predict_marginals(tensors[k])
        loss = _cross_entropy(marginals, targets[k])
        objective = loss + _regulariser(classifier)
        optimizer_.zero_grad(set_to_none=True)
        objective.backward()
        optimizer_.step()
        losses.append(float(loss.detach()))
        if step % eval_every == 0 or step == n_steps:
            validate(step, losses)
            losses = []
    classifier.load_state_dict(best_state[0])
    result.seconds = time.perf_counter() - tic
    return result


def _cross_entropy(marginals: torch.Tensor, targets: torch.Tensor, **kwargs: Any) -> torch.Tensor:
    return torch.nn.functional.nll_loss(torch.log(marginals.clamp_min(1e-8)), targets, **kwargs)


def _regulariser(classifier: torch.nn.Module) -> torch.Tensor:
    regulariser = getattr(classifier, "regulariser", None)
    return regulariser() if callable(regulariser) else torch.zeros(())


def _lbfgs(
    machine: InferenceMachine,
    tensors: list[GraphTensors],
    targets: list[torch.Tensor],
    n_steps: int,
    learning_rate: float,
    eval_every: int,
    validate: Callable[[int, list[float]], None],
) -> None:
    """Full-batch L-BFGS on the mean cross-entropy over every training point.

    In chunks of ``eval_every`` iterations with a validation after each; the graphs' gradients
    are summed one graph at a time, so memory is one graph's unrolled passes.
    """
    classifier = machine.classifier
    n_points = sum(len(t) for t in targets)
    optimizer = torch.optim.LBFGS(
        classifier.parameters(),
        lr=learning_rate,
        max_iter=eval_every,
        history_size=20,
        line_search_fn="strong_wolfe",
        tolerance_grad=1e-7,
        tolerance_change=1e-10,
    )

    def closure() -> torch.Tensor:
        optimizer.zero_grad(set_to_none=True)
        classifier.train(True)
        total = 0.0
        for graph, target in zip(tensors, targets, strict=True):
            marginals = machine.predict_marginals(graph)
            loss = _cross_entropy(marginals, target, reduction="sum") / n_points
            loss.backward()
            total += float(loss.detach())
        regulariser = _regulariser(classifier)
        if regulariser.requires_grad:
            regulariser.backward()
        return torch.tensor(total + float(regulariser.detach()))

    done = 0
    while done < n_steps:
        optimizer.param_groups[0]["max_iter"] = min(eval_every, n_steps - done)
        loss = optimizer.step(closure)
        done += optimizer.param_groups[0]["max_iter"]
        validate(done, [float(loss)])
