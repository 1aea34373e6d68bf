"""Loopy belief propagation (sum-product, log space) over a graph's directed edges.

The inference of :class:`~dagger_gym.structured.crf.PairwiseCRF`: one message per directed edge
(an ``(n_edges, C)`` tensor), all updated at once from the previous ones (a synchronous,
"flooding" schedule), damped (``new = damping * old + (1 - damping) * update``), each update one
``logsumexp`` over an ``(n_edges, C, C)`` tensor, chunked when large. On a tree with
``damping=0`` it is exact once the iterations reach the diameter. :func:`bp_beliefs` adds the
pairwise beliefs and the Bethe entropy that approximate maximum likelihood needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from dagger_gym.structured.graph import Graph

__all__ = ["EdgeTensors", "bp_beliefs", "bp_messages", "check_bp_settings"]

_CHUNK = 1 << 22
"""Elements of one ``(edges, C, C)`` tensor in a message update (bounds the memory)."""


@dataclass
class EdgeTensors:
    """A graph's edges as tensors, sorted by type (each type a contiguous slice)."""

    src: torch.Tensor
    dst: torch.Tensor
    reverse: torch.Tensor
    slices: list[tuple[int, int, int]]  # (type, start, stop)

    @classmethod
    def of(cls, graph: Graph) -> EdgeTensors:
        """``graph``'s edges reordered by type, with the reverses renumbered to match."""
        order = np.argsort(graph.edge_types, kind="stable")
        position = np.empty_like(order)
        position[order] = np.arange(len(order))
        counts = np.bincount(graph.edge_types, minlength=graph.n_edge_types)
        stops = np.cumsum(counts)
        slices = [(t, int(stops[t] - counts[t]), int(stops[t])) for t in range(len(counts))]
        return cls(
            torch.from_numpy(graph.src[order]),
            torch.from_numpy(graph.dst[order]),
            torch.from_numpy(position[graph.reverse[order]]),
            [s for s in slices if s[2] > s[1]],
        )


def _pieces(start: int, stop: int, n_classes: int) -> list[tuple[int, int]]:
    step = max(1, _CHUNK // (n_classes * n_classes))
    return [(a, min(a + step, stop)) for a in range(start, stop, step)]


def check_bp_settings(damping: float, n_iterations: int) -> None:
    """A ValueError naming the setting if BP cannot run with it."""
    if not 0.0 <= damping < 1.0:
        raise ValueError(f"damping must be in [0, 1) (0 = no damping), got {damping}.")
    if n_iterations < 1:
        raise ValueError(f"n_iterations must be at least 1, got {n_iterations}.")


def bp_messages(
    unary: torch.Tensor, pair: torch.Tensor, edges: EdgeTensors, n_iter: int, damping: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Loopy sum-product BP: the log messages ``(n_edges, C)`` and log beliefs ``(n, C)``."""
    messages = torch.zeros(len(edges.src), unary.shape[1], dtype=unary.dtype)
    for _ in range(n_iter):
        cavity = unary.index_add(0, edges.dst, messages)[edges.src] - messages[edges.reverse]
        update = torch.empty_like(messages)
        for t, start, stop in edges.slices:
            for a, b in _pieces(start, stop, unary.shape[1]):
                update[a:b] = torch.logsumexp(cavity[a:b, :, None] + pair[t], dim=1)
        update -= torch.logsumexp(update, dim=1, keepdim=True)
        messages = update if damping == 0.0 else damping * messages + (1 - damping) * update
    return messages, unary.index_add(0, edges.dst, messages)


def bp_beliefs(
    unary: torch.Tensor, pair: torch.Tensor, edges: EdgeTensors, n_iter: int, damping: float
) -> tuple[torch.Tensor, torch.Tensor, float]:
    """BP's node beliefs, summed pairwise beliefs per type and the Bethe entropy."""
    c = unary.shape[1]
    messages, beliefs = bp_messages(unary, pair, edges, n_iter, damping)
    log_node = torch.log_softmax(beliefs, dim=1)
    node = log_node.exp()
    degree = torch.bincount(edges.dst, minlength=len(unary)).to(node.dtype)
    entropy = float(((degree - 1) * (node * log_node).sum(1)).sum())  # -(d_i - 1) H(b_i)
    q_pair = torch.zeros(len(pair), c, c, dtype=torch.float64)
    for t, start, stop in edges.slices:
        for a, b in _pieces(start, stop, c):
            src, dst = edges.src[a:b], edges.dst[a:b]
            keep = src < dst
            if not keep.any():
                continue
            left = (beliefs[src] - messages[edges.reverse[a:b]])[keep]
            right = (beliefs[dst] - messages[a:b])[keep]
            logits = (left[:, :, None] + pair[t] + right[:, None, :]).reshape(-1, c * c)
            log_q = torch.log_softmax(logits, dim=1)
            q = log_q.exp()
            entropy -= float((q * log_q).sum())
            q_pair[t] += q.sum(0).reshape(c, c).double()
    return node.double(), q_pair, entropy
