"""Inference machines: a learned probabilistic classifier applied over a graph, pass after pass.

Reference §4.2 (Ross, Munoz, Hebert & Bagnell, CVPR 2011): instead of computing messages from a
graphical model's potentials, loopy belief propagation's messages are the outputs of a learned
classifier ``h``. The input of ``h`` at a node is the node's features and the aggregated
messages it receives (per edge type, the mean of the incoming class distributions); its output
is a distribution over the node's classes. Two message schemes:

- ``"bp"`` (BPIM, Figure 10): a message per directed edge. The message ``i -> j`` is ``h`` at i
  on the messages i received from every neighbour but j (a), and the marginal of i is ``h`` on
  all of them (b).
- ``"mean_field"`` (MFIM): a node sends its current marginal to every neighbour.

A pass updates every message at once from the previous pass's messages (a synchronous, "flooding"
schedule: one pass is a few matrix products, so 10^5-node scenes run in well under a second).
The prediction is the last pass's marginals, or their average over the passes (``average=True``,
the form Theorem 4.3 bounds). Everything is torch, so back-propagation through the unrolled
passes (BPIM-B) uses the same code.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import torch
from torch import nn

from dagger_gym.learners.losses import action_scores
from dagger_gym.structured.graph import Graph

__all__ = ["MESSAGES", "GraphTensors", "InferenceMachine", "Inputs", "input_size"]

MESSAGES = ("bp", "mean_field")
"""The message schemes of :class:`InferenceMachine`."""
MessageKind = Literal["bp", "mean_field"]
Start = Literal["uniform", "ideal"]

_CHUNK = 1 << 17
"""Rows per classifier call without gradients (bounds the memory of a 10^6-edge pass)."""


def input_size(n_features: int, n_classes: int, n_edge_types: int = 1) -> int:
    """The classifier's input width: the features, then one class distribution per edge type."""
    return n_features + n_edge_types * n_classes


@dataclass
class GraphTensors:
    """A :class:`Graph` as torch tensors (made once per graph, reused by every pass)."""

    graph: Graph
    features: torch.Tensor
    src: torch.Tensor
    dst: torch.Tensor
    reverse: torch.Tensor
    types: torch.Tensor
    degree: torch.Tensor

    @classmethod
    def of(cls, graph: Graph) -> GraphTensors:
        """Wrap ``graph``'s arrays (features shared, not copied)."""
        return cls(
            graph,
            torch.from_numpy(graph.features),
            torch.from_numpy(graph.src),
            torch.from_numpy(graph.dst),
            torch.from_numpy(graph.reverse),
            torch.from_numpy(graph.edge_types),
            torch.from_numpy(graph.degree()),
        )


@dataclass
class Inputs:
    """The classifier inputs one pass met, with the class each one should predict."""

    rows: np.ndarray
    targets: np.ndarray


class InferenceMachine:
    """Message-passing inference with a learned classifier (reference §4.2, Figures 9-10).

    Args:
        classifier: Maps ``(batch, input_size)`` inputs to ``(batch, n_classes)`` scores, read
            through :func:`~dagger_gym.learners.action_scores` (a logistic
            :class:`~dagger_gym.policies.LinearPolicy`, an SB3 ``MlpPolicy``, or a module with
            ``action_scores``); the distribution is their softmax.
        n_classes: The number of classes.
        n_edge_types: Edge types of the graphs (1 for point clouds, 2 for chains).
        messages: ``"bp"`` or ``"mean_field"`` (module docstring).
        n_passes: Passes over the graph.
        average: Predict the mean marginal over the passes instead of the last one.

    Raises:
        ValueError: For an unknown message scheme or fewer than one pass.
    """

    def __init__(
        self,
        classifier: nn.Module,
        n_classes: int,
        n_edge_types: int = 1,
        messages: MessageKind = "bp",
        n_passes: int = 3,
        average: bool = False,
    ) -> None:
        if messages not in MESSAGES:
            raise ValueError(f"messages must be one of {MESSAGES}, got {messages!r}.")
        if n_passes < 1:
            raise ValueError(f"n_passes must be at least 1, got {n_passes}.")
        self.classifier = classifier
        self.n_classes = int(n_classes)
        self.n_edge_types = int(n_edge_types)
        self.messages: MessageKind = messages
        self.n_passes = int(n_passes)
        self.average = bool(average)

    @property
    def n_inputs(self) -> int:
        """The classifier's input width (features plus one distribution per edge type)."""
        space = getattr(self.classifier, "observation_space", None)
        if space is not None and getattr(space, "shape", None):
            return int(space.shape[0])
        for module in self.classifier.modules():
            if isinstance(module, nn.Linear):
                return int(module.in_features)
        raise TypeError(
            f"cannot tell the input width of a {type(self.classifier).__name__}: give it an "
            "observation_space or an nn.Linear first layer."
        )

    # ------------------------------------------------------------------ the classifier
    def distribution(self, rows: torch.Tensor) -> torch.Tensor:
        """``h``'s class distribution on input rows (softmax of the classifier's scores)."""
        return torch.softmax(action_scores(self.classifier, rows), dim=1)

    def _apply(self, rows: torch.Tensor) -> torch.Tensor:
        if torch.is_grad_enabled() or len(rows) <= _CHUNK:
            return self.distribution(rows)
        return torch.cat([self.distribution(rows[s : s + _CHUNK]) for s in _chunks(len(rows))])

    # ------------------------------------------------------------------ messages
    def _aggregate(self, g: GraphTensors, sums: torch.Tensor, degree: torch.Tensor) -> torch.Tensor:
        """Mean incoming distribution per edge type (uniform where a type has no edge)."""
        uniform = torch.full_like(sums, 1.0 / self.n_classes)
        mean = sums / degree.clamp_min(1.0).unsqueeze(-1)
        mean = torch.where((degree > 0).unsqueeze(-1), mean, uniform)
        return mean.reshape(len(mean), -1)

    def _incoming(self, g: GraphTensors, edge_messages: torch.Tensor) -> torch.Tensor:
        """``(n_nodes, n_edge_types, n_classes)``: the sum of the messages each node receives."""
        n = g.graph.n_nodes
        flat = torch.zeros(n * self.n_edge_types, self.n_classes, dtype=edge_messages.dtype)
        flat = flat.index_add(0, g.dst * self.n_edge_types + g.types, edge_messages)
        return flat.reshape(n, self.n_edge_types, self.n_classes)

    def node_rows(self, g: GraphTensors, edge_messages: torch.Tensor) -> torch.Tensor:
        """Inputs of the marginals: each node's features and all its incoming messages."""
        context = self._aggregate(g, self._incoming(g, edge_messages), g.degree)
        return torch.cat([g.features, context], dim=1)

    def edge_rows(self, g: GraphTensors, edge_messages: torch.Tensor) -> torch.Tensor:
        """Inputs of the BP messages ``i -> j``: i's features and its messages but j's."""
        sums = self._incoming(g, edge_messages)[g.src]  # (E, T, C) at the sender
        degree = g.degree[g.src].clone()
        back = edge_messages[g.reverse]  # j -> i, arriving at i with the reverse edge's type
        back_type = g.types[g.reverse]
        rows = torch.arange(len(sums))
        sums = sums.clone()
        sums[rows, back_type] = sums[rows, back_type] - back
        degree[rows, back_type] = degree[rows, back_type] - 1.0
        context = self._aggregate(g, sums, degree)
        return torch.cat([g.features[g.src], context], dim=1)

    def start_messages(self, g: GraphTensors, start: Start) -> torch.Tensor:
        """First messages: uniform, or the ideal marginals (the truth, one-hot) of the senders.

        BP's messages live on edges, mean field's on nodes (the sender's marginal, so one row
        per edge either way: the edge's message is its sender's marginal).
        """
        if start == "ideal":
            labels = g.graph.labels
            if labels is None:
                raise ValueError("start='ideal' needs a labelled graph (Graph(labels=...)).")
            onehot = torch.nn.functional.one_hot(torch.from_numpy(labels), self.n_classes)
            return onehot.to(torch.float32)[g.src]
        if start != "uniform":
            raise ValueError(f"start must be 'uniform' or 'ideal', got {start!r}.")
        return torch.full((g.graph.n_edges, self.n_classes), 1.0 / self.n_classes)

    # ------------------------------------------------------------------ passes
    def passes(
        self, graph: Graph | GraphTensors, start: Start = "uniform"
    ) -> Iterator[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
        """Run the passes; yield ``(marginals, node_rows, edge_rows)`` after each.

        ``node_rows`` are the inputs the marginals came from; ``edge_rows`` those of the BP
        messages (for mean field, the same as ``node_rows``: the messages are the marginals).
        With gradients enabled the passes stay differentiable (back-propagation).
        """
        g = graph if isinstance(graph, GraphTensors) else GraphTensors.of(graph)
        messages = self.start_messages(g, start)
        for _ in range(self.n_passes):
            rows = self.node_rows(g, messages)
            marginals = self._apply(rows)
            if self.messages == "bp":
                edge_rows = self.edge_rows(g, messages)
                messages = self._apply(edge_rows)
            else:
                edge_rows = rows
                messages = marginals[g.src]
            yield marginals, rows, edge_rows

    def predict_marginals(self, graph: Graph | GraphTensors) -> torch.Tensor:
        """The prediction: the last pass's marginals, or their mean (``average``)."""
        total: torch.Tensor | None = None
        last = torch.empty(0)
        for marginals, _, _ in self.passes(graph):
            last = marginals
            total = marginals if total is None else total + marginals
        if self.average and total is not None:
            return total / self.n_passes
        return last

    @torch.no_grad()
    def predict(self, graph: Graph) -> np.ndarray:
        """The predicted class of every node, ``(n_nodes,)`` int64."""
        self.classifier.train(False)
        return self.predict_marginals(graph).argmax(dim=1).numpy().astype(np.int64)

    @torch.no_grad()
    def met_inputs(
        self, graph: Graph, start: Start, rows_per_pass: int | None, rng: np.random.Generator
    ) -> list[Inputs]:
        """The inputs inference meets on a labelled graph, with their ideal targets.

        Each pass gives the rows of the marginals (target: the node's class) and, for BP, of the
        messages (target: the sender's class), ``rows_per_pass`` of them drawn at random (all
        with None). From ``start="ideal"`` the messages never change (the ideal classifier
        h_0 of Algorithm 4.2 returns the truth), so one pass is all there is to meet.
        """
        labels = graph.labels
        if labels is None:
            raise ValueError("training needs labelled graphs (Graph(labels=...)).")
        g = GraphTensors.of(graph)
        out: list[Inputs] = []
        if start == "ideal":
            messages = self.start_messages(g, "ideal")
            rows = [(self.node_rows(g, messages), labels)]
            if self.messages == "bp":
                rows.append((self.edge_rows(g, messages), labels[graph.src]))
            out.extend(_sampled(r, t, rows_per_pass, rng) for r, t in rows)
            return out
        self.classifier.train(False)
        for _, node_rows, edge_rows in self.passes(g, start):
            out.append(_sampled(node_rows, labels, rows_per_pass, rng))
            if self.messages == "bp":
                out.append(_sampled(edge_rows, labels[graph.src], rows_per_pass, rng))
        return out

    def hyperparameters(self) -> dict[str, Any]:
        """The machine's settings (for a results table)."""
        return {"messages": self.messages, "n_passes": self.n_passes, "average": self.average}


def _chunks(n: int) -> range:
    return range(0, n, _CHUNK)


def _sampled(
    rows: torch.Tensor, targets: np.ndarray, count: int | None, rng: np.random.Generator
) -> Inputs:
    array = rows.numpy()
    if count is not None and count < len(array):
        pick = np.sort(rng.choice(len(array), size=count, replace=False))
        return Inputs(array[pick].copy(), targets[pick].copy())
    return Inputs(array.copy(), np.asarray(targets).copy())
