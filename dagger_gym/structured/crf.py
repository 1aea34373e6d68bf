"""The CRF baseline of Table 1 (reference §4.2, CRF row): a pairwise CRF with loopy BP.

Table 1's CRF is "a conditional random field trained using loopy belief propagation for
approximate inference" (Kumar, August & Hebert, 2005). :class:`PairwiseCRF` is a log-linear
pairwise CRF over a :class:`~dagger_gym.structured.graph.Graph`::

    log p(y | x) = sum_i theta_u(i, y_i) + sum_{undirected {i, j}} P[t](y_i, y_j) - log Z(x)
    theta_u(i, c) = W[c] . x_i + b[c]

``P[t][y_i, y_j]`` is the potential of a directed edge ``i -> j`` of type ``t``. Every
undirected edge is stored both ways, so ``P[type of its reverse] = P[t].T`` keeps the two one
potential: the parameters are one matrix per pair of reverse types (a chain's "from the left"
and "from the right" share one, transposed), and a type that is its own reverse (a kNN graph's
edges) gets a symmetric one. Which type reverses which is read from the graphs.

Training maximises the pseudo-likelihood (Besag, 1975): the log-probability of each node's true
label given its neighbours' *true* labels, a softmax over the node's classes, so the objective is
exact, convex and one matrix product per evaluation (the neighbours' labels are counted per edge
type and class). Its mean over the training nodes plus ``l2 / 2 * ||params||^2`` is minimised by
L-BFGS (strong-Wolfe line search), full batch over all the training graphs. Pseudo-likelihood
conditions on neighbours that are always right, so where labels are spatially coherent (a
point's neighbours nearly always share its class) it puts the weight on the couplings and little
on the features, and BP, which starts from no labels, can lock whole regions into one class
(measured on the point clouds: 0.42 test accuracy against 0.46 for its own unary part).

``method="bp"`` is how Table 1's CRF was trained (Kumar et al. 2005 found BP-based learning
better than pseudo-likelihood for such fields): the unary part is first fitted alone (a logistic
regression, the couplings held at zero, L-BFGS), then all the parameters by approximate maximum
likelihood, ``bp_steps`` Adam steps on the gradient of ``-log p(y | x)`` with loopy BP's node and
pairwise beliefs in place of the exact marginals (empirical minus expected sufficient
statistics; exact on a tree). Adam, not L-BFGS: where BP has not converged the beliefs' gradient
is not the gradient of the Bethe value, and a line search stalls on the mismatch.

Inference is loopy belief propagation: sum-product in log space, one message per directed edge
(an ``(n_edges, C)`` tensor), all updated at once from the previous ones (a synchronous,
"flooding" schedule), damped (``new = damping * old + (1 - damping) * update``), each update one
``logsumexp`` over an ``(n_edges, C, C)`` tensor (chunked when large). On a tree with
``damping=0`` it is exact once the iterations reach the diameter. Predictions are the argmax of
the beliefs.

No maintained Python library fitted, so the CRF is implemented here in torch. What was checked:
pystruct 0.3.2 (its last release, 2018) ships no wheel and its sdist does not build on Python
3.11 with current setuptools (``use_2to3 is invalid``; its setup.py imports numpy undeclared).
pgmpy 1.1.2 has no loopy BP: ``BeliefPropagation`` calibrates a junction tree (exponential in
the treewidth of a kNN graph), ``BeliefPropagationWithMessagePassing`` refuses loops and recurses
in Python over the factors, and ``Mplp`` (MAP only) loops in Python over factors after pairing
every two edges, hopeless for 10^5-node graphs; nor does it learn feature-conditioned potentials.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np
import torch
import torch.nn.functional as F

from dagger_gym.structured.graph import Graph
from dagger_gym.structured.loopy_bp import (
    EdgeTensors,
    bp_beliefs,
    bp_messages,
    check_bp_settings,
)

__all__ = ["CRF_METHODS", "PairwiseCRF"]

CRF_METHODS = ("pseudo_likelihood", "bp")
"""The training methods of :meth:`PairwiseCRF.fit`."""
Method = Literal["pseudo_likelihood", "bp"]
_Closure = Callable[..., torch.Tensor]  # an objective; back-propagates unless backward=False


def _labels(graph: Graph) -> np.ndarray:
    assert graph.labels is not None
    return graph.labels


def _ones(n: int) -> torch.Tensor:
    return torch.ones(n, dtype=torch.float64)


class PairwiseCRF:
    """A log-linear pairwise CRF: linear unary potentials, one pairwise matrix per edge type.

    Args:
        n_features: The width of the node features.
        n_classes: The number of classes ``C``.
        n_edge_types: Edge types of the graphs (1 for point clouds, 2 for chains).
        l2: The weight of ``l2 / 2 * ||params||^2`` in the training objective.
        reverse_types: For each edge type, the type of its edges' reverses (``(1, 0)`` for a
            chain); None reads it from the first graph given (one type is its own reverse).

    Attributes:
        weight: ``(C, n_features)`` float64, the unary weights ``W``.
        bias: ``(C,)`` float64, the unary biases ``b``.
        pair_weights: ``(n_pairs, C, C)`` float64, one matrix per pair of reverse types
            (None until the reverse types are known); see :meth:`pairwise`.

    Raises:
        ValueError: For sizes below 1 (classes below 2), a negative ``l2`` or reverse types
            that are not a pairing of the edge types.
    """

    def __init__(
        self,
        n_features: int,
        n_classes: int,
        n_edge_types: int = 1,
        l2: float = 1e-3,
        reverse_types: Sequence[int] | None = None,
    ) -> None:
        if n_features < 1 or n_classes < 2 or n_edge_types < 1:
            raise ValueError(
                f"n_features and n_edge_types must be at least 1 and n_classes at least 2, got "
                f"{n_features}, {n_edge_types} and {n_classes}."
            )
        if not l2 >= 0.0:
            raise ValueError(f"l2 must be non-negative, got {l2}.")
        self.n_features, self.n_classes = int(n_features), int(n_classes)
        self.n_edge_types, self.l2 = int(n_edge_types), float(l2)
        self.weight = torch.zeros(self.n_classes, self.n_features, dtype=torch.float64)
        self.bias = torch.zeros(self.n_classes, dtype=torch.float64)
        self.pair_weights: torch.Tensor | None = None
        self.reverse_types: tuple[int, ...] | None = None
        if reverse_types is None and n_edge_types == 1:
            reverse_types = (0,)
        if reverse_types is not None:
            self._set_reverse_types(tuple(int(r) for r in reverse_types))

    # ------------------------------------------------------------------ parameters
    def _set_reverse_types(self, reverse: tuple[int, ...]) -> None:
        types = range(self.n_edge_types)
        if len(reverse) != self.n_edge_types or any(
            r not in types or reverse[r] != t for t, r in enumerate(reverse)
        ):
            raise ValueError(
                f"reverse_types must pair the {self.n_edge_types} edge types (reverse_types[t] "
                f"the type of the reverse of a type-t edge, an involution), got {reverse}."
            )
        self.reverse_types = reverse
        owners = sorted({min(t, r) for t, r in enumerate(reverse)})
        self._pair_of = [owners.index(min(t, r)) for t, r in enumerate(reverse)]
        self.pair_weights = torch.zeros(
            len(owners), self.n_classes, self.n_classes, dtype=torch.float64
        )

    def _params(self) -> list[torch.Tensor]:
        assert self.pair_weights is not None
        return [self.weight, self.bias, self.pair_weights]

    def pairwise(self) -> torch.Tensor:
        """``(n_edge_types, C, C)``: ``P[t][y_i, y_j]``, the potential of an edge i -> j of type t.

        ``P[reverse_types[t]] == P[t].T``, and a type that is its own reverse is symmetric.
        """
        if self.pair_weights is None:
            raise ValueError("the reverse edge types are unknown: fit the CRF on graphs first.")
        assert self.reverse_types is not None
        mats = []
        for t, r in enumerate(self.reverse_types):
            a = self.pair_weights[self._pair_of[t]]
            mats.append((a + a.T) / 2 if r == t else (a if t < r else a.T))
        return torch.stack(mats)

    def unary(self, graph: Graph) -> torch.Tensor:
        """``(n_nodes, C)`` float32: the unary potentials ``W x_i + b`` of ``graph``'s nodes."""
        self._check(graph)
        features = torch.from_numpy(graph.features)
        return torch.addmm(self.bias.float(), features, self.weight.float().T)

    # ------------------------------------------------------------------ checks
    def _check(self, graph: Graph, labelled: bool = False) -> None:
        width = graph.features.shape[1]
        if width != self.n_features:
            raise ValueError(
                f"graph features have width {width}; the CRF has n_features={self.n_features}."
            )
        if graph.n_classes != self.n_classes or graph.n_edge_types != self.n_edge_types:
            raise ValueError(
                f"the graph has {graph.n_classes} classes and {graph.n_edge_types} edge types; "
                f"the CRF has n_classes={self.n_classes} and n_edge_types={self.n_edge_types}."
            )
        if labelled and graph.labels is None:
            raise ValueError("fit needs labelled graphs (Graph(labels=...)): one has none.")
        pairs = np.unique(graph.edge_types * self.n_edge_types + graph.edge_types[graph.reverse])
        found = dict(zip(pairs // self.n_edge_types, pairs % self.n_edge_types, strict=True))
        if len(found) < len(pairs):
            raise ValueError(
                "edges of one type have reverses of several types: the CRF needs one reverse "
                "type per edge type (graph.edge_types[graph.reverse])."
            )
        if self.reverse_types is None and found:  # an edgeless graph tells nothing
            self._set_reverse_types(tuple(int(found.get(t, t)) for t in range(self.n_edge_types)))
        for t, r in found.items():
            assert self.reverse_types is not None
            if self.reverse_types[t] != r:
                raise ValueError(
                    f"the graph's type-{t} edges have reverses of type {r}; the CRF has "
                    f"reverse_types={self.reverse_types}."
                )

    # ------------------------------------------------------------------ training
    def fit(
        self,
        graphs: Sequence[Graph],
        max_iter: int = 100,
        method: Method = "pseudo_likelihood",
        n_iterations: int = 10,
        damping: float = 0.5,
        bp_steps: int = 30,
        bp_learning_rate: float = 0.05,
    ) -> dict[str, float]:
        """Fit the parameters on labelled graphs (module docstring).

        Starts from the current parameters (zero at construction), so a second call goes on.

        Args:
            graphs: The training graphs, each with labels.
            max_iter: L-BFGS iterations at most (for each stage with ``method="bp"``).
            method: ``"pseudo_likelihood"``, or ``"bp"``: the unary part alone, then
                approximate maximum likelihood with loopy BP's beliefs.
            n_iterations: BP iterations per gradient (``method="bp"`` only).
            damping: BP damping (``method="bp"`` only).
            bp_steps: Adam steps of the approximate maximum likelihood (``method="bp"``).
            bp_learning_rate: Their step size.

        Returns:
            ``objective`` (the final value of the objective minimised), ``iterations``
            (L-BFGS iterations, both stages), ``nodes`` and ``seconds``.

        Raises:
            ValueError: For an empty or unlabelled training set, graphs that do not match the
                CRF, an unknown method, ``max_iter < 1`` or bad BP settings.
        """
        if method not in CRF_METHODS:
            raise ValueError(f"method must be one of {CRF_METHODS}, got {method!r}.")
        if max_iter < 1:
            raise ValueError(f"max_iter must be at least 1, got {max_iter}.")
        check_bp_settings(damping, n_iterations)
        if not graphs:
            raise ValueError("graphs is empty: give at least one labelled graph.")
        for graph in graphs:
            self._check(graph, labelled=True)
        if self.reverse_types is None:  # no edges at all
            self._set_reverse_types(tuple(range(self.n_edge_types)))
        if bp_steps < 1 or not bp_learning_rate > 0:
            raise ValueError(
                f"bp_steps must be at least 1 and bp_learning_rate positive, got {bp_steps} "
                f"and {bp_learning_rate}."
            )
        start = time.perf_counter()
        if method == "pseudo_likelihood":
            objective, iterations = self._minimise(self._pseudo_likelihood(graphs), max_iter)
        else:
            unary = self._pseudo_likelihood(graphs, couplings=False)
            _, iterations = self._minimise(unary, max_iter, [self.weight, self.bias])
            bp = self._bethe_likelihood(graphs, n_iterations, damping)
            objective = self._descend(bp, bp_steps, bp_learning_rate)
            iterations += bp_steps
        seconds, nodes = time.perf_counter() - start, sum(g.n_nodes for g in graphs)
        return {
            "objective": objective,
            "iterations": iterations,
            "nodes": nodes,
            "seconds": seconds,
        }

    def _penalty(self) -> torch.Tensor:
        return self.l2 / 2 * torch.stack([p.square().sum() for p in self._params()]).sum()

    def _minimise(
        self, closure_of: _Closure, max_iter: int, params: list[torch.Tensor] | None = None
    ) -> tuple[float, int]:
        params = self._params() if params is None else params
        for p in params:
            p.requires_grad_(True)
        optimiser = torch.optim.LBFGS(
            params, lr=1.0, max_iter=max_iter, history_size=20, line_search_fn="strong_wolfe"
        )

        def closure() -> torch.Tensor:
            optimiser.zero_grad()
            return closure_of()

        try:
            optimiser.step(closure)
            with torch.no_grad():
                objective = float(closure_of(backward=False))
        finally:
            for p in params:
                p.requires_grad_(False).grad = None
        return objective, int(optimiser.state[params[0]].get("n_iter", 0))

    def _descend(self, closure_of: _Closure, steps: int, learning_rate: float) -> float:
        """``steps`` Adam steps on every parameter; the objective after the last."""
        params = self._params()
        for p in params:
            p.requires_grad_(True)
        optimiser = torch.optim.Adam(params, lr=learning_rate)
        try:
            for _ in range(steps):
                optimiser.zero_grad()
                closure_of()
                optimiser.step()
        finally:
            for p in params:
                p.requires_grad_(False).grad = None
        with torch.no_grad():
            return float(closure_of(backward=False))

    def _pseudo_likelihood(self, graphs: Sequence[Graph], couplings: bool = True) -> _Closure:
        """The mean negative log pseudo-likelihood (plus the penalty) as an L-BFGS closure.

        ``couplings=False`` leaves the pairwise term out: the unary part's logistic regression.
        """
        c, t_c = self.n_classes, self.n_edge_types * self.n_classes
        features = torch.from_numpy(np.concatenate([g.features for g in graphs])).double()
        labels = torch.from_numpy(np.concatenate([_labels(g) for g in graphs]))
        counts = torch.zeros(len(labels), t_c, dtype=torch.float64)  # neighbour labels per type
        offset = 0
        for g in graphs:
            cells = (g.dst + offset) * t_c + g.edge_types * c + _labels(g)[g.src]
            counts.view(-1).index_add_(0, torch.from_numpy(cells), _ones(len(cells)))
            offset += g.n_nodes

        def objective(backward: bool = True) -> torch.Tensor:
            scores = torch.addmm(self.bias, features, self.weight.T)
            if couplings:
                scores = scores + counts @ self.pairwise().reshape(t_c, c)
            loss = F.cross_entropy(scores, labels) + self._penalty()
            if backward:
                loss.backward()
            return loss.detach()

        return objective

    def _bethe_likelihood(self, graphs: Sequence[Graph], n_iter: int, damping: float) -> _Closure:
        """The Bethe approximation of the mean ``-log p(y | x)``, gradients from BP's beliefs."""
        c, n_total = self.n_classes, sum(g.n_nodes for g in graphs)
        data = [(g, EdgeTensors.of(g), torch.from_numpy(_labels(g))) for g in graphs]
        truth = torch.zeros(self.n_edge_types * c * c, dtype=torch.float64)  # true label pairs
        for g in graphs:
            keep, y = g.src < g.dst, _labels(g)  # each undirected edge once
            cells = (g.edge_types[keep] * c + y[g.src[keep]]) * c + y[g.dst[keep]]
            truth.index_add_(0, torch.from_numpy(cells), _ones(len(cells)))
        truth = truth.reshape(-1, c, c)

        def objective(backward: bool = True) -> torch.Tensor:
            pair = self.pairwise()
            surrogate, entropy = -(truth * pair).sum(), 0.0
            for g, edges, y in data:
                unary = torch.addmm(self.bias, torch.from_numpy(g.features).double(), self.weight.T)
                with torch.no_grad():
                    q_node, q_pair, h = bp_beliefs(
                        unary.float(), pair.float(), edges, n_iter, damping
                    )
                surrogate = surrogate + (q_node * unary).sum() + (q_pair * pair).sum()
                surrogate = surrogate - unary.gather(1, y[:, None]).sum()
                entropy += h
            loss = surrogate / n_total + self._penalty()
            if backward:
                loss.backward()
            return loss.detach() + entropy / n_total  # expected - true score + Bethe entropy

        return objective

    # ------------------------------------------------------------------ inference
    @torch.no_grad()
    def marginals(self, graph: Graph, n_iterations: int = 10, damping: float = 0.5) -> torch.Tensor:
        """Loopy BP's node marginals (the normalised beliefs).

        Args:
            graph: The graph (labels unused).
            n_iterations: Synchronous message updates.
            damping: The weight of the old message in each update, in ``[0, 1)``.

        Returns:
            ``(n_nodes, C)`` float32, each row summing to 1.

        Raises:
            ValueError: For a graph that does not match the CRF or bad BP settings.
        """
        check_bp_settings(damping, n_iterations)
        unary, c = self.unary(graph), self.n_classes
        pair = torch.zeros(1, c, c) if self.pair_weights is None else self.pairwise().float()
        _, beliefs = bp_messages(unary, pair, EdgeTensors.of(graph), n_iterations, damping)
        return torch.softmax(beliefs, dim=1)

    def predict(self, graph: Graph, n_iterations: int = 10, damping: float = 0.5) -> np.ndarray:
        """``(n_nodes,)`` int64: the argmax of BP's beliefs (arguments as :meth:`marginals`)."""
        return self.marginals(graph, n_iterations, damping).argmax(1).numpy().astype(np.int64)

    @torch.no_grad()
    def predict_unary(self, graph: Graph) -> np.ndarray:
        """``(n_nodes,)`` int64: the argmax of the unary potentials alone (no context)."""
        return self.unary(graph).argmax(1).numpy().astype(np.int64)
