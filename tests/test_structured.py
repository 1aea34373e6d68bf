"""Inference machines (reference §4.2): the graph, the messages, DAgger and back-propagation."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from support import blobs_graph

from dagger_gym.data import DatasetError
from dagger_gym.structured import (
    Graph,
    GraphSplits,
    GraphTensors,
    InferenceMachine,
    evaluate,
    input_size,
    make_classifier,
    scores,
    train_backprop,
)
from dagger_gym.trainers import StructuredDAgger


def _path_graph() -> Graph:
    # 0 - 1 - 2, features of width 1
    return Graph(
        np.zeros((3, 1), np.float32),
        src=[0, 1, 1, 2],
        dst=[1, 0, 2, 1],
        n_classes=2,
        labels=[0, 1, 1],
    )


def test_every_edge_knows_its_reverse_and_a_one_way_edge_is_refused():
    graph = _path_graph()
    assert np.array_equal(graph.src[graph.reverse], graph.dst)
    assert np.array_equal(graph.dst[graph.reverse], graph.src)
    with pytest.raises(ValueError, match="has no reverse"):
        Graph(np.zeros((2, 1)), src=[0], dst=[1], n_classes=2)
    with pytest.raises(ValueError, match="self-loops"):
        Graph(np.zeros((2, 1)), src=[0, 1, 1], dst=[1, 0, 1], n_classes=2)
    with pytest.raises(ValueError, match="labels must be 3 classes"):
        Graph(np.zeros((3, 1)), src=[], dst=[], n_classes=2, labels=[0, 2, 1])


def test_a_neighbour_list_becomes_a_symmetric_graph_without_duplicates():
    neighbours = np.array([[1, 2], [0, 0], [1, -1]])
    graph = Graph.from_neighbours(np.zeros((3, 2)), neighbours, n_classes=2)
    pairs = set(zip(graph.src.tolist(), graph.dst.tolist(), strict=True))
    assert pairs == {(0, 1), (1, 0), (0, 2), (2, 0), (1, 2), (2, 1)}
    assert graph.n_edges == 6


def test_a_chain_types_its_edges_by_direction():
    graph = Graph.chain(np.zeros((4, 1)), n_classes=2)
    from_left = graph.edge_types == 0
    assert np.all(graph.dst[from_left] == graph.src[from_left] + 1)
    assert np.all(graph.dst[~from_left] == graph.src[~from_left] - 1)
    assert graph.degree().tolist() == [[0, 1], [1, 1], [1, 1], [1, 0]]


class _Echo(torch.nn.Module):
    """Scores = log of the aggregated messages: h passes on what it was told."""

    def action_scores(self, rows: torch.Tensor) -> torch.Tensor:
        return torch.log(rows[:, 1:].clamp_min(1e-9))


def test_a_bp_message_leaves_out_what_the_receiver_said():
    graph = _path_graph()
    machine = InferenceMachine(_Echo(), n_classes=2, messages="bp", n_passes=1)
    g = GraphTensors.of(graph)
    messages = torch.tensor([[1.0, 0.0], [0.0, 1.0], [0.2, 0.8], [0.6, 0.4]])
    edge_rows = machine.edge_rows(g, messages)[:, 1:]
    # Edge 1 -> 0 aggregates what 1 heard from 2 only (edge 3: [0.6, 0.4]), not from 0.
    assert torch.allclose(edge_rows[1], torch.tensor([0.6, 0.4]))
    # Edge 1 -> 2 aggregates what 1 heard from 0 only (edge 0: [1, 0]).
    assert torch.allclose(edge_rows[2], torch.tensor([1.0, 0.0]))
    # Node 0's only neighbour is the receiver: nothing else to say, so uniform.
    assert torch.allclose(edge_rows[0], torch.tensor([0.5, 0.5]))
    node_rows = machine.node_rows(g, messages)[:, 1:]
    assert torch.allclose(node_rows[1], torch.tensor([0.8, 0.2]))  # mean of [1, 0] and [0.6, 0.4]


def test_ideal_inputs_carry_the_truth_of_the_neighbours():
    graph = _path_graph()
    machine = InferenceMachine(_Echo(), n_classes=2, messages="mean_field")
    inputs = machine.met_inputs(graph, "ideal", None, np.random.default_rng(0))
    assert len(inputs) == 1  # h_0 returns the truth: the messages never change
    assert inputs[0].rows[:, 1:].tolist() == [[0, 1], [0.5, 0.5], [0, 1]]
    assert inputs[0].targets.tolist() == [0, 1, 1]


@pytest.fixture(scope="module")
def blobs():
    rng = np.random.default_rng(0)
    return (
        [blobs_graph(rng) for _ in range(4)],
        [blobs_graph(rng)],
        [blobs_graph(rng) for _ in range(2)],
    )


def _no_context_accuracy(train, test):
    x = np.concatenate([g.features for g in train])
    y = np.concatenate([g.labels for g in train])
    means = np.stack([x[y == k].mean(axis=0) for k in range(3)])
    predicted = [np.argmin(((g.features[:, None] - means) ** 2).sum(-1), axis=1) for g in test]
    return scores(predicted, [g.labels for g in test], 3)["accuracy"]


def _linear_machine(messages="bp"):
    return InferenceMachine(
        make_classifier("linear", input_size(3, 3), 3), n_classes=3, messages=messages
    )


@pytest.mark.parametrize("messages", ["bp", "mean_field"])
def test_dagger_trains_a_machine_that_uses_its_neighbours(blobs, messages):
    train, val, test = blobs
    machine = _linear_machine(messages)
    model = StructuredDAgger(machine, GraphSplits(train, val), rows_per_pass=800, seed=0)
    model.learn(4)  # Algorithm 4.2 with N = 4: one round per inference over the graphs
    history = model.round_history
    assert [row["round"] for row in history] == [1, 2, 3, 4]
    assert np.array_equal(np.unique(model.dataset.rounds), [1, 2, 3, 4])  # D aggregates
    assert len(model.dataset) == sum(row["rows"] for row in history)
    accuracy = evaluate(machine, test)["accuracy"]
    assert accuracy > _no_context_accuracy(train, test) + 0.1
    best = max(history, key=lambda row: row["eval_macro_f1"])
    assert model.best_round == best["round"]
    assert evaluate(machine, val)["macro_f1"] == pytest.approx(best["eval_macro_f1"])


def test_the_first_round_meets_the_inputs_of_the_ideal_marginals(blobs):
    train, val, _ = blobs
    model = StructuredDAgger(_linear_machine(), GraphSplits(train, val), rows_per_pass=None)
    model.learn(1)
    first = model.dataset.observations[: train[0].n_nodes]
    truth = np.eye(3)[train[0].labels]
    neighbours = [truth[train[0].src[train[0].dst == i]].mean(axis=0) for i in range(5)]
    assert np.allclose(first[:5, 3:], neighbours)  # each node hears its neighbours' truth


def test_a_saved_run_resumes_where_it_stopped(blobs, tmp_path):
    train, val, test = blobs
    splits = GraphSplits(train, val)
    model = StructuredDAgger(_linear_machine(), splits, rows_per_pass=300, seed=1)
    model.checkpoint_dir = str(tmp_path)
    model.learn(2)
    resumed = StructuredDAgger.resume(tmp_path, env=splits)
    assert resumed._round == 2 and len(resumed.dataset) == len(model.dataset)
    assert np.array_equal(resumed.machine.predict(test[0]), model.machine.predict(test[0]))
    resumed.learn(1)
    assert resumed._round == 3 and resumed.round_history[-1]["round"] == 3
    assert len(resumed.dataset) > len(model.dataset)


def test_a_damaged_dataset_or_graphs_of_another_width_are_refused(blobs, tmp_path):
    train, val, _ = blobs
    model = StructuredDAgger(_linear_machine(), GraphSplits(train, val), rows_per_pass=100)
    model.learn(1)
    path = model.save_dataset(tmp_path / "d")
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(DatasetError):
        model.load_dataset(path)
    assert len(model.dataset) > 0  # what was collected is still there
    wide = InferenceMachine(make_classifier("linear", input_size(5, 3), 3), n_classes=3)
    with pytest.raises(ValueError, match="inputs of width 6"):
        StructuredDAgger(wide, GraphSplits(train, val))


def test_back_propagation_lowers_the_loss_of_the_unrolled_passes(blobs):
    train, val, _ = blobs
    machine = InferenceMachine(make_classifier("mlp", input_size(3, 3), 3), n_classes=3)
    result = train_backprop(machine, train, val, n_steps=40, eval_every=20)
    assert [row["step"] for row in result.history] == [0, 20, 40]
    assert result.history[-1]["train_loss"] < result.history[1]["train_loss"]
    assert result.best["val_accuracy"] >= result.history[0]["val_accuracy"]


def _full_batch_loss(machine, graphs):
    with torch.no_grad():
        losses = [
            torch.nn.functional.nll_loss(
                torch.log(machine.predict_marginals(GraphTensors.of(g)).clamp_min(1e-8)),
                torch.from_numpy(g.labels),
                reduction="sum",
            )
            for g in graphs
        ]
    return float(sum(losses)) / sum(g.n_nodes for g in graphs)


def test_full_batch_lbfgs_reaches_a_lower_loss_than_as_many_adam_steps(blobs):
    train, val, _ = blobs
    start = _full_batch_loss(_linear_machine(), train)
    losses = {}
    for optimizer in ("adam", "lbfgs"):
        machine = _linear_machine()
        rate = 1.0 if optimizer == "lbfgs" else 1e-2
        result = train_backprop(machine, train, val, 20, rate, 10, optimizer=optimizer)
        assert [row["step"] for row in result.history] == [0, 10, 20]
        losses[optimizer] = _full_batch_loss(machine, train)
    assert losses["lbfgs"] < losses["adam"] < start
    with pytest.raises(ValueError, match="optimizer must be 'adam' or 'lbfgs'"):
        train_backprop(_linear_machine(), train, val, optimizer="sgd")


def test_macro_f1_weighs_a_rare_class_as_much_as_a_common_one():
    truth = np.array([0] * 98 + [1, 1])
    predicted = np.zeros(100, np.int64)  # never the rare class
    result = scores(predicted, truth, 2)
    assert result["accuracy"] == pytest.approx(0.98)
    assert result["macro_f1"] == pytest.approx((2 * 98 / (98 + 100) + 0.0) / 2)
    assert result["micro_f1"] == result["accuracy"]


def test_graphs_that_do_not_fit_the_machine_are_refused(blobs):
    train, val, _ = blobs
    machine = InferenceMachine(make_classifier("linear", input_size(3, 4), 4), n_classes=4)
    with pytest.raises(ValueError, match="the machine has 4"):
        StructuredDAgger(machine, GraphSplits(train, val))
    with pytest.raises(ValueError, match="val is empty"):
        StructuredDAgger(_linear_machine(), GraphSplits(train, []))
    with pytest.raises(ValueError, match="metric must be one of"):
        StructuredDAgger(_linear_machine(), GraphSplits(train, val), metric="f1")


def test_a_union_of_graphs_infers_each_as_it_would_alone(blobs):
    train, val, _ = blobs
    machine = InferenceMachine(make_classifier("mlp", input_size(3, 3), 3), n_classes=3)
    union, offsets = Graph.union([val[0], train[0]])
    together = machine.predict(union)
    assert np.array_equal(together[: offsets[1]], machine.predict(val[0]))
    assert np.array_equal(together[offsets[1] :], machine.predict(train[0]))
    assert union.n_edges == val[0].n_edges + train[0].n_edges


def test_the_averaged_prediction_is_the_mean_marginal_over_the_passes(blobs):
    train, _, _ = blobs
    classifier = make_classifier("mlp", input_size(3, 3), 3)
    machine = InferenceMachine(classifier, n_classes=3, n_passes=3, average=True)
    with torch.no_grad():
        passes = [m for m, _, _ in machine.passes(train[0])]
        averaged = machine.predict_marginals(train[0])
    assert torch.allclose(averaged, torch.stack(passes).mean(dim=0))
    assert not torch.allclose(averaged, passes[-1])
