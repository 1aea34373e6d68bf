"""Graphs of a structured prediction: nodes with features, directed edges both ways, labels.

An inference machine (reference §4.2) passes messages along every edge of an undirected graph in
both directions, so a :class:`Graph` stores each undirected edge as two directed ones, and for
each directed edge ``i -> j`` the index of its reverse ``j -> i`` (a BP-style message from i to j
leaves out what j told i, Figure 10). Edges may be typed (a chain's "from the left" and "from
the right"); messages are aggregated per type.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Graph"]


@dataclass(frozen=True)
class Graph:
    """One structured input: node features, directed edges (both ways), optional labels.

    Build one with :meth:`from_neighbours` (a k-nearest-neighbour list, made symmetric) or
    :meth:`chain` (a sequence, each node linked to the one before and after it).

    Attributes:
        features: ``(n_nodes, n_features)`` float32.
        src: ``(n_edges,)`` int64, the sender of each directed edge.
        dst: ``(n_edges,)`` int64, its receiver.
        reverse: ``(n_edges,)`` int64, the index of the edge ``dst -> src``.
        edge_types: ``(n_edges,)`` int64 in ``[0, n_edge_types)``.
        n_edge_types: How many edge types there are (messages are aggregated per type).
        labels: ``(n_nodes,)`` int64 in ``[0, n_classes)``, or None for an unlabelled graph.
        n_classes: The number of classes.
    """

    features: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    n_classes: int
    labels: np.ndarray | None = None
    edge_types: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    n_edge_types: int = 1
    reverse: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def __post_init__(self) -> None:
        features = np.ascontiguousarray(self.features, dtype=np.float32)
        if features.ndim != 2:
            raise ValueError(f"features must be (n_nodes, n_features), got {features.shape}.")
        if not np.isfinite(features).all():
            raise ValueError("features hold NaN or infinite values: clean them before the graph.")
        n = len(features)
        src = np.asarray(self.src, dtype=np.int64).reshape(-1)
        dst = np.asarray(self.dst, dtype=np.int64).reshape(-1)
        if len(src) != len(dst):
            raise ValueError(f"src and dst differ in length ({len(src)} and {len(dst)}).")
        if len(src) and (min(src.min(), dst.min()) < 0 or max(src.max(), dst.max()) >= n):
            raise ValueError(f"edges must join nodes 0..{n - 1}.")
        if np.any(src == dst):
            raise ValueError("a node cannot send a message to itself: drop the self-loops.")
        if self.n_classes < 2:
            raise ValueError(f"n_classes must be at least 2, got {self.n_classes}.")
        types = np.asarray(self.edge_types, dtype=np.int64).reshape(-1)
        if len(types) == 0:
            types = np.zeros(len(src), np.int64)
        if len(types) != len(src) or (len(types) and types.max() >= self.n_edge_types):
            raise ValueError(
                f"edge_types must give each of the {len(src)} edges a type below "
                f"n_edge_types={self.n_edge_types}."
            )
        object.__setattr__(self, "features", features)
        object.__setattr__(self, "src", src)
        object.__setattr__(self, "dst", dst)
        object.__setattr__(self, "edge_types", types)
        object.__setattr__(self, "reverse", _reverse_edges(src, dst, n))
        if self.labels is not None:
            labels = np.asarray(self.labels, dtype=np.int64).reshape(-1)
            if len(labels) != n or (n and (labels.min() < 0 or labels.max() >= self.n_classes)):
                raise ValueError(f"labels must be {n} classes in 0..{self.n_classes - 1}.")
            object.__setattr__(self, "labels", labels)

    @property
    def n_nodes(self) -> int:
        """The number of nodes."""
        return len(self.features)

    @property
    def n_edges(self) -> int:
        """The number of directed edges (twice the undirected ones)."""
        return len(self.src)

    def degree(self) -> np.ndarray:
        """Incoming edges per node and type, ``(n_nodes, n_edge_types)`` float32."""
        out = np.zeros((self.n_nodes, self.n_edge_types), np.float32)
        np.add.at(out, (self.dst, self.edge_types), 1.0)
        return out

    def subgraph(self, nodes: np.ndarray) -> Graph:
        """The graph induced on ``nodes`` (renumbered in the given order)."""
        nodes = np.asarray(nodes, dtype=np.int64)
        index = np.full(self.n_nodes, -1, np.int64)
        index[nodes] = np.arange(len(nodes))
        keep = (index[self.src] >= 0) & (index[self.dst] >= 0)
        return Graph(
            self.features[nodes],
            index[self.src[keep]],
            index[self.dst[keep]],
            self.n_classes,
            None if self.labels is None else self.labels[nodes],
            self.edge_types[keep],
            self.n_edge_types,
        )

    @classmethod
    def union(cls, graphs: list[Graph]) -> tuple[Graph, np.ndarray]:
        """The graphs side by side as one (no edge between them), and where each one starts.

        Inference on the union gives every graph the marginals it gets alone (messages never
        cross), in one batched pass instead of one per graph: a fold of 700 short words runs
        as one graph.

        Returns:
            The union, and ``(len(graphs) + 1,)`` node offsets: graph k's nodes are
            ``offsets[k]:offsets[k + 1]``.
        """
        if not graphs:
            raise ValueError("union needs at least one graph.")
        first = graphs[0]
        for g in graphs:
            if (g.n_classes, g.n_edge_types) != (first.n_classes, first.n_edge_types):
                raise ValueError("graphs of a union must share n_classes and n_edge_types.")
        offsets = np.cumsum([0] + [g.n_nodes for g in graphs]).astype(np.int64)
        labelled = all(g.labels is not None for g in graphs)
        union = cls(
            np.concatenate([g.features for g in graphs]),
            np.concatenate([g.src + o for g, o in zip(graphs, offsets, strict=False)]),
            np.concatenate([g.dst + o for g, o in zip(graphs, offsets, strict=False)]),
            first.n_classes,
            np.concatenate([g.labels for g in graphs if g.labels is not None])
            if labelled
            else None,
            np.concatenate([g.edge_types for g in graphs]),
            first.n_edge_types,
        )
        return union, offsets

    @classmethod
    def from_neighbours(
        cls,
        features: np.ndarray,
        neighbours: np.ndarray,
        n_classes: int,
        labels: np.ndarray | None = None,
    ) -> Graph:
        """The symmetric graph of a neighbour list (an edge wherever either lists the other).

        Args:
            features: ``(n, d)`` node features.
            neighbours: ``(n, k)`` indices of each node's neighbours (its own index and
                negative entries are ignored).
            n_classes: The number of classes.
            labels: Optional true classes.
        """
        neighbours = np.asarray(neighbours, dtype=np.int64)
        n, k = neighbours.shape
        rows = np.repeat(np.arange(n, dtype=np.int64), k)
        cols = neighbours.reshape(-1)
        keep = (cols >= 0) & (cols != rows)
        a, b = np.minimum(rows[keep], cols[keep]), np.maximum(rows[keep], cols[keep])
        pairs = np.unique(a * n + b)
        a, b = pairs // n, pairs % n
        return cls(features, np.concatenate([a, b]), np.concatenate([b, a]), n_classes, labels)

    @classmethod
    def chain(cls, features: np.ndarray, n_classes: int, labels: np.ndarray | None = None) -> Graph:
        """A sequence: node t linked to t - 1 and t + 1; type 0 comes from the left, 1 the right."""
        n = len(features)
        left = np.arange(n - 1, dtype=np.int64)
        src = np.concatenate([left, left + 1])
        dst = np.concatenate([left + 1, left])
        types = np.concatenate([np.zeros(n - 1, np.int64), np.ones(n - 1, np.int64)])
        return cls(features, src, dst, n_classes, labels, types, n_edge_types=2)


def _reverse_edges(src: np.ndarray, dst: np.ndarray, n: int) -> np.ndarray:
    """For each edge ``i -> j`` the index of ``j -> i``; a ValueError if one is missing."""
    if len(src) == 0:
        return np.zeros(0, np.int64)
    keys = src * n + dst
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    wanted = dst * n + src
    position = np.searchsorted(sorted_keys, wanted)
    position = np.minimum(position, len(keys) - 1)
    found = sorted_keys[position] == wanted
    if not found.all():
        missing = int(np.flatnonzero(~found)[0])
        raise ValueError(
            f"edge {src[missing]} -> {dst[missing]} has no reverse: messages run both ways, so "
            "give every edge in both directions (Graph.from_neighbours makes a list symmetric)."
        )
    if len(np.unique(keys)) != len(keys):
        raise ValueError("an edge is listed twice: give each directed edge once.")
    return order[position]
