"""The CRF baseline of Table 1: pseudo-likelihood / BP training and loopy BP inference."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch
from support import blobs_graph

from dagger_gym.structured.crf import PairwiseCRF
from dagger_gym.structured.graph import Graph
from dagger_gym.structured.metrics import scores


def _rising_chain(rng: np.random.Generator, n: int = 300, n_classes: int = 3) -> Graph:
    """Runs of 3 to 6 equal labels, each run's label one above the last (mod n_classes)."""
    runs = rng.integers(3, 7, size=n)
    labels = (np.repeat(np.arange(n), runs)[:n] + rng.integers(n_classes)) % n_classes
    features = np.eye(n_classes)[labels] + rng.normal(scale=1.0, size=(n, n_classes))
    return Graph.chain(features.astype(np.float32), n_classes, labels)


def _log_scores(crf: PairwiseCRF, graph: Graph) -> tuple[torch.Tensor, np.ndarray]:
    """The unnormalised log-probability of every labelling (brute force), and the labellings."""
    unary = crf.unary(graph).double()
    pair = crf.pairwise()
    keep = graph.src < graph.dst
    src, dst, types = graph.src[keep], graph.dst[keep], graph.edge_types[keep]
    labellings = np.array(list(itertools.product(range(crf.n_classes), repeat=graph.n_nodes)))
    y = torch.from_numpy(labellings)
    total = unary.T[y, torch.arange(graph.n_nodes)].sum(1)
    total = total + pair[types, y[:, src], y[:, dst]].sum(1)
    return total, labellings


def _randomise(crf: PairwiseCRF, seed: int = 0) -> None:
    generator = torch.Generator().manual_seed(seed)
    for p in (crf.weight, crf.bias, crf.pair_weights):
        assert p is not None
        p.copy_(torch.randn(p.shape, generator=generator, dtype=torch.float64))


@pytest.fixture(scope="module")
def blobs() -> tuple[list[Graph], list[Graph]]:
    rng = np.random.default_rng(0)
    return [blobs_graph(rng) for _ in range(4)], [blobs_graph(rng) for _ in range(2)]


def test_loopy_bp_beats_the_unary_potentials_alone(blobs):
    train, test = blobs
    crf = PairwiseCRF(3, 3)
    info = crf.fit(train)
    assert info["nodes"] == 2400 and 1 <= info["iterations"] <= 100
    truth = [g.labels for g in test]
    unary = scores([crf.predict_unary(g) for g in test], truth, 3)["accuracy"]
    bp = scores([crf.predict(g) for g in test], truth, 3)["accuracy"]
    assert bp > unary + 0.15
    pair = crf.pairwise()[0]
    assert torch.equal(pair, pair.T)  # one edge type, its own reverse: symmetric
    off_diagonal = ~torch.eye(3, dtype=torch.bool)
    assert ((pair.diag()[:, None] - pair)[off_diagonal] > 0.5).all()  # neighbours agree


def test_marginals_are_normalised_and_exact_on_a_chain(blobs):
    crf = PairwiseCRF(3, 3)
    crf.fit(blobs[0], max_iter=5)
    loopy = crf.marginals(blobs[1][0])
    assert loopy.shape == (600, 3) and torch.allclose(loopy.sum(1), torch.ones(600))

    rng = np.random.default_rng(1)
    chain = Graph.chain(rng.normal(size=(4, 2)).astype(np.float32), 3)
    crf = PairwiseCRF(2, 3, n_edge_types=2)
    crf.marginals(chain)  # learns the reverse types (1, 0) from the chain
    _randomise(crf)
    log_scores, labellings = _log_scores(crf, chain)
    weights = torch.softmax(log_scores, 0)
    exact = torch.stack(
        [(weights[:, None] * torch.eye(3)[labellings[:, i]]).sum(0) for i in range(4)]
    )
    undamped = crf.marginals(chain, n_iterations=3, damping=0.0).double()
    damped = crf.marginals(chain, n_iterations=60, damping=0.5).double()
    assert torch.allclose(undamped, exact, atol=1e-5)
    assert torch.allclose(damped, exact, atol=1e-4)
    assert np.array_equal(crf.predict(chain, n_iterations=3, damping=0.0), exact.argmax(1).numpy())


def test_a_chain_learns_an_asymmetric_potential():
    rng = np.random.default_rng(2)
    crf = PairwiseCRF(3, 3, n_edge_types=2)
    crf.fit([_rising_chain(rng) for _ in range(4)])
    assert crf.reverse_types == (1, 0)
    pair = crf.pairwise()
    assert torch.equal(pair[1], pair[0].T)  # one undirected potential per pair of nodes
    for k in range(3):  # edge i -> i + 1 is type 0: label k is followed by k + 1, never k - 1
        assert pair[0][k, (k + 1) % 3] > pair[0][(k + 1) % 3, k] + 1.0


def test_bp_training_is_exact_maximum_likelihood_on_a_tree():
    rng = np.random.default_rng(3)
    chain = _rising_chain(rng, n=6)
    crf = PairwiseCRF(3, 3, n_edge_types=2, l2=0.1)
    info = crf.fit([chain], method="bp", n_iterations=6, damping=0.0)
    log_scores, labellings = _log_scores(crf, chain)
    truth = np.flatnonzero((labellings == chain.labels).all(1))[0]
    nll = float(torch.logsumexp(log_scores, 0) - log_scores[truth]) / chain.n_nodes
    penalty = 0.1 / 2 * sum(float(p.square().sum()) for p in crf._params())
    assert info["objective"] == pytest.approx(nll + penalty, rel=1e-4)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda crf, g: crf.fit([]), "graphs is empty"),
        (lambda crf, g: crf.fit([Graph(g.features, g.src, g.dst, 3)]), "labelled graphs"),
        (lambda crf, g: crf.fit([g], method="exact"), "method must be one of"),
        (lambda crf, g: crf.fit([g], max_iter=0), "max_iter must be at least 1"),
        (lambda crf, g: crf.marginals(g, damping=1.0), r"damping must be in \[0, 1\)"),
        (lambda crf, g: crf.predict(g, damping=-0.1), r"damping must be in \[0, 1\)"),
        (lambda crf, g: crf.predict(g, n_iterations=0), "n_iterations must be at least 1"),
        (lambda crf, g: crf.predict(Graph(g.features[:, :2], g.src, g.dst, 3)), "width 2"),
        (lambda crf, g: crf.predict_unary(Graph(g.features, g.src, g.dst, 4)), "n_classes=3"),
        (
            lambda crf, g: crf.marginals(Graph.chain(g.features, 3)),
            "2 edge types; the CRF has n_classes=3 and n_edge_types=1",
        ),
    ],
)
def test_bad_inputs_are_refused(blobs, call, message):
    with pytest.raises(ValueError, match=message):
        call(PairwiseCRF(3, 3), blobs[1][0])


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="n_classes at least 2"):
        PairwiseCRF(3, 1)
    with pytest.raises(ValueError, match="l2 must be non-negative"):
        PairwiseCRF(3, 3, l2=-1.0)
    with pytest.raises(ValueError, match="reverse_types must pair the 2 edge types"):
        PairwiseCRF(3, 3, n_edge_types=2, reverse_types=(1, 1))
    chain = Graph.chain(np.zeros((5, 3), np.float32), 3)
    with pytest.raises(ValueError, match=r"reverses of type 1; the CRF has reverse_types=\(0, 1\)"):
        PairwiseCRF(3, 3, n_edge_types=2, reverse_types=(0, 1)).predict(chain)
