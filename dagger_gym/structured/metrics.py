"""The scores of Table 1 (reference §4.2): accuracy, macro-F1 and micro-F1 of node labels.

Macro-F1 is the unweighted mean over the classes of each class's F1, so a rare class (a wire, a
pole) weighs as much as the ground; micro-F1 pools the true positives, false positives and false
negatives of every class first. With one label per node, micro-F1 pooled over a set of nodes
equals their accuracy; Table 1's micro-F1 differs from its accuracy in the fourth decimal
because it was averaged differently, so :func:`scores` also reports the per-graph mean
(``graph_micro_f1``) when given several graphs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["confusion", "scores"]


def confusion(predicted: np.ndarray, truth: np.ndarray, n_classes: int) -> np.ndarray:
    """``(n_classes, n_classes)`` counts, rows the true class, columns the predicted one."""
    predicted = np.asarray(predicted, dtype=np.int64).reshape(-1)
    truth = np.asarray(truth, dtype=np.int64).reshape(-1)
    if predicted.shape != truth.shape:
        raise ValueError(f"{len(predicted)} predictions for {len(truth)} labels.")
    return np.bincount(truth * n_classes + predicted, minlength=n_classes**2).reshape(
        n_classes, n_classes
    )


def _f1(counts: np.ndarray) -> np.ndarray:
    tp = np.diag(counts).astype(np.float64)
    predicted, actual = counts.sum(axis=0), counts.sum(axis=1)
    denominator = predicted + actual
    return np.divide(2 * tp, denominator, out=np.zeros_like(tp), where=denominator > 0)


def scores(
    predicted: Sequence[np.ndarray] | np.ndarray,
    truth: Sequence[np.ndarray] | np.ndarray,
    n_classes: int,
) -> dict[str, float]:
    """Accuracy, macro-F1 and micro-F1 over every node of one graph or several.

    Args:
        predicted: Predicted classes (one array, or one per graph).
        truth: True classes, the same shapes.
        n_classes: The number of classes (macro-F1 averages over the classes that occur in
            the truth or the predictions).

    Returns:
        ``accuracy``, ``macro_f1``, ``micro_f1`` (pooled), ``graph_micro_f1`` (mean over
        graphs) and ``f1_<class index>`` for every class.
    """
    if isinstance(predicted, np.ndarray):
        predicted, truth = [predicted], [np.asarray(truth)]
    if len(predicted) != len(truth) or not predicted:
        raise ValueError("give one array of predictions per array of labels (at least one).")
    per_graph = [confusion(p, t, n_classes) for p, t in zip(predicted, truth, strict=True)]
    counts = np.sum(per_graph, axis=0)
    f1 = _f1(counts)
    seen = (counts.sum(axis=0) + counts.sum(axis=1)) > 0
    total = counts.sum()
    accuracy = float(np.trace(counts) / total) if total else float("nan")
    out = {
        "accuracy": accuracy,
        "macro_f1": float(f1[seen].mean()) if seen.any() else float("nan"),
        "micro_f1": accuracy,
        "graph_micro_f1": float(np.mean([np.trace(c) / max(c.sum(), 1) for c in per_graph])),
    }
    out.update({f"f1_{k}": float(f1[k]) for k in range(n_classes)})
    return out
