"""The reference's Table 1 (3D point clouds): inference machines against a CRF and no context.

Reference §4.2 (Ross, Munoz, Hebert & Bagnell, CVPR 2011), on the synthetic lidar scans of
``DaggerGym/PointCloud-v0`` (:mod:`dagger_gym.envs.pointcloud`; the real VMR-Oakland data are
not available here). For each seed, disjoint scenes of the train, val and test splits (scene
``seed * n + i`` of each), ``--points`` lidar returns each, a ``--k``-nearest-neighbour graph,
and these methods, each with the logistic linear classifier and with an MLP:

| row | what is trained | how |
| --- | --- | --- |
| no context | the classifier on the features alone | the same learner, no edges |
| CRF | a pairwise CRF, loopy-BP inference | approximate ML with BP (``PairwiseCRF``, "bp") |
| BPIM-D | BP-style messages, ``--passes`` passes | DAgger, Algorithm 4.2 (exact FTL / warm FTL) |
| BPIM-B | the same machine | back-propagation through the unrolled passes (Adam, per scene) |
| BPIM-B L-BFGS | the same machine | the same objective, full-batch L-BFGS (linear only) |
| BPIM-DB | the same machine | back-propagation started from BPIM-D's classifier |
| MFIM | mean-field messages | DAgger |

(The CRF has no classifier to swap: its row is the same in both blocks.) BPIM-B is run twice
because its result depends on the optimiser: stochastic Adam steps (the reference's kind of
back-propagation, which on some seeds settles where the rare classes are lost) and full-batch
L-BFGS to convergence (what the objective itself is worth; ``--lbfgs-iterations``; for the MLP
it would cost about 550 s a seed, so it runs only for the classifiers in ``--lbfgs``). Every
trained method
keeps its best iteration (or step) on the validation scenes by macro-F1. Printed: accuracy,
macro-F1 (the mean of the five classes' F1: wires and poles count as much as the ground) and
micro-F1 on the test scenes, as mean and 95% interval over the seeds; micro-F1 is the mean over
test scenes of each scene's pooled micro-F1 (pooled over all test points it equals the
accuracy, one label per point). Then the reference's ordering, checked row by row, and the
reference's own numbers beside.

Seeds run in ``--workers`` processes (default 2, one per core of the 2-core machine the
30-minute budget is for), one torch thread each.

    python benchmarks/table1_pointcloud.py [--seeds 3] [--workers 2] [--points 10000]
        [--train-scenes 6] [--val-scenes 2] [--test-scenes 4] [--iterations 5] [--bp-steps 300]
        [--lbfgs linear] [--lbfgs-iterations 150]
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import torch
from seeds import interval  # benchmarks/ is on the path

from dagger_gym.envs.pointcloud.scene import CLASSES
from dagger_gym.envs.pointcloud.scenes import split_graphs
from dagger_gym.learners import ConvexFTL, WarmStartFTL
from dagger_gym.structured import (
    Graph,
    GraphSplits,
    InferenceMachine,
    PairwiseCRF,
    input_size,
    make_classifier,
    scores,
    train_backprop,
)
from dagger_gym.trainers import StructuredDAgger

C = len(CLASSES)
REFERENCE = {
    "BPIM-D": (0.9795, 0.8206, 0.9799),
    "BPIM-B": (0.9728, 0.6504, 0.9706),
    "BPIM-DB": (0.9807, 0.8305, 0.9811),
    "MFIM": (0.9807, 0.8355, 0.9811),
    "CRF": (0.9750, 0.8067, 0.9751),
}
"""Table 1's 3D point-cloud columns (accuracy, macro-F1, micro-F1) on VMR-Oakland."""
BP_RATES = {"linear": 0.03, "mlp": 0.01}
"""Adam's step size for back-propagation through the passes, per classifier (measured: a
linear BPIM-B at 0.01 for 300 steps stays below the no-context classifier's macro-F1)."""
METHODS = ("no context", "CRF", "BPIM-D", "BPIM-B", "BPIM-B L-BFGS", "BPIM-DB", "MFIM")
MACHINES = ("BPIM-D", "BPIM-B", "BPIM-B L-BFGS", "BPIM-DB", "MFIM")
COLUMNS = ("accuracy", "macro_f1", "micro_f1")


def test_scores(predict, graphs: list[Graph]) -> tuple[float, float, float]:
    """Accuracy and macro-F1 pooled over the test points; micro-F1 averaged over scenes."""
    result = scores([predict(g) for g in graphs], [g.labels for g in graphs], C)
    return result["accuracy"], result["macro_f1"], result["graph_micro_f1"]


def without_edges(graph: Graph) -> Graph:
    empty = np.zeros(0, np.int64)
    return Graph(graph.features, empty, empty, C, graph.labels)


def learner_for(kind: str):
    if kind == "linear":
        return ConvexFTL(max_iter=60, chunk_size=65536)
    return WarmStartFTL(batch_size=256)


def dagger(
    machine: InferenceMachine, graphs: GraphSplits, kind: str, seed: int, args: argparse.Namespace
) -> StructuredDAgger:
    """Algorithm 4.2 on the round loop, the best round kept by validation macro-F1."""
    learner = learner_for(kind)
    return StructuredDAgger(machine, graphs, learner, rows_per_pass=args.rows_per_pass, seed=seed)


def machine(kind: str, messages: str, width: int, seed: int, passes: int) -> InferenceMachine:
    classifier = make_classifier(kind, input_size(width, C), C, seed=seed)
    return InferenceMachine(classifier, C, 1, messages, n_passes=passes)


def one_seed(seed: int, args: argparse.Namespace) -> dict[str, dict[str, tuple]]:
    tic = time.perf_counter()
    train = split_graphs(
        "train", args.train_scenes, args.points, args.k, first=seed * args.train_scenes
    )
    val = split_graphs("val", args.val_scenes, args.points, args.k, first=seed * args.val_scenes)
    test = split_graphs(
        "test", args.test_scenes, args.points, args.k, first=seed * args.test_scenes
    )
    width = train[0].features.shape[1]
    print(f"seed {seed}: scenes made in {time.perf_counter() - tic:.0f} s", flush=True)
    crf = PairwiseCRF(width, C)
    crf.fit(train, method="bp")
    crf_row = test_scores(crf.predict, test)
    out: dict[str, dict[str, tuple]] = {}
    for kind in args.classifiers:
        rows: dict[str, tuple] = {"CRF": crf_row}
        timings: list[str] = []

        def timed(
            name: str, row: tuple, start: float, rows: dict = rows, timings: list = timings
        ) -> None:
            rows[name] = row
            timings.append(f"{name} {time.perf_counter() - start:.0f} s")

        start = time.perf_counter()
        plain = machine(kind, "mean_field", width, seed, passes=1)
        bare = [without_edges(g) for g in train]
        dagger(plain, GraphSplits(bare, [without_edges(g) for g in val]), kind, seed, args).learn(
            1 if kind == "linear" else 3
        )
        timed("no context", test_scores(plain.predict, [without_edges(g) for g in test]), start)
        start = time.perf_counter()
        bp = machine(kind, "bp", width, seed, args.passes)
        dagger(bp, GraphSplits(train, val), kind, seed, args).learn(args.iterations)
        timed("BPIM-D", test_scores(bp.predict, test), start)
        start = time.perf_counter()
        rate = args.bp_lr or BP_RATES[kind]
        train_backprop(bp, train, val, args.bp_steps, rate, args.bp_steps // 5, seed=seed)
        timed("BPIM-DB", test_scores(bp.predict, test), start)
        start = time.perf_counter()
        scratch = machine(kind, "bp", width, seed, args.passes)
        train_backprop(scratch, train, val, args.bp_steps, rate, args.bp_steps // 5, seed=seed)
        timed("BPIM-B", test_scores(scratch.predict, test), start)
        if kind in args.lbfgs:
            start = time.perf_counter()
            converged = machine(kind, "bp", width, seed, args.passes)
            iterations = args.lbfgs_iterations
            train_backprop(
                converged, train, val, iterations, 1.0, iterations // 3, optimizer="lbfgs"
            )
            timed("BPIM-B L-BFGS", test_scores(converged.predict, test), start)
        start = time.perf_counter()
        mf = machine(kind, "mean_field", width, seed, args.passes)
        dagger(mf, GraphSplits(train, val), kind, seed, args).learn(args.iterations)
        timed("MFIM", test_scores(mf.predict, test), start)
        print(f"  {kind}: " + ", ".join(timings), flush=True)
        out[kind] = rows
    return out


def report(results: list[dict[str, dict[str, tuple]]], args: argparse.Namespace) -> None:
    print(
        f"\nTable 1, synthetic 3D point clouds: {len(results)} seeds x {args.test_scenes} test "
        f"scenes of {args.points} points (k={args.k}, {args.passes} passes, "
        f"{args.iterations} DAgger iterations); mean +- 95% interval"
    )
    header = "".join(f"{c:>20}" for c in COLUMNS)
    for kind in args.classifiers:
        print(f"\n{kind} classifier{'':<10}{header}{'reference (A / macro / micro)':>34}")
        means = {}
        for method in METHODS:
            if method not in results[0][kind]:
                print(f"  {method:<24}{'not run (--lbfgs)':>20}")
                continue
            values = np.array([seed_rows[kind][method] for seed_rows in results])
            mean, half = interval(values)
            means[method] = mean
            cells = "".join(f"{m:>13.4f} +-{h:.3f}" for m, h in zip(mean, half, strict=True))
            ref = REFERENCE.get(method)
            ref_cells = " / ".join(f"{v:.4f}" for v in ref) if ref else "-"
            print(f"  {method:<24}{cells}{ref_cells:>34}")
        macro = {m: v[1] for m, v in means.items()}
        checks = [
            (
                f"{m} above no context (macro-F1)",
                macro[m] > macro["no context"],
            )
            for m in MACHINES
            if m in macro
        ]
        checks += [
            (f"BPIM-D's macro-F1 above {b}'s", macro["BPIM-D"] > macro[b])
            for b in ("BPIM-B", "BPIM-B L-BFGS")
            if b in macro
        ]
        checks.append(("BPIM-DB at least BPIM-D (macro-F1)", macro["BPIM-DB"] >= macro["BPIM-D"]))
        for text, holds in checks:
            print(f"  the reference's ordering: {text}: {'holds' if holds else 'does NOT hold'}")


def _one_thread() -> None:
    torch.set_num_threads(1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--points", type=int, default=10_000)
    parser.add_argument("--k", type=int, default=8)
    parser.add_argument("--train-scenes", type=int, default=6)
    parser.add_argument("--val-scenes", type=int, default=2)
    parser.add_argument("--test-scenes", type=int, default=4)
    parser.add_argument("--passes", type=int, default=3)
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--rows-per-pass", type=int, default=2000)
    parser.add_argument("--bp-steps", type=int, default=300)
    parser.add_argument(
        "--bp-lr", type=float, default=None, help="Adam's step (default: linear 0.03, MLP 0.01)"
    )
    parser.add_argument("--classifiers", nargs="+", default=["linear", "mlp"])
    parser.add_argument(
        "--lbfgs", nargs="*", default=["linear"], help="classifiers also given BPIM-B by L-BFGS"
    )
    parser.add_argument("--lbfgs-iterations", type=int, default=150)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    tic = time.perf_counter()
    if args.workers > 1 and args.seeds > 1:
        with ProcessPoolExecutor(min(args.workers, args.seeds), initializer=_one_thread) as pool:
            results = list(pool.map(one_seed, range(args.seeds), [args] * args.seeds))
    else:
        results = [one_seed(seed, args) for seed in range(args.seeds)]
    report(results, args)
    print(f"\n{time.perf_counter() - tic:.0f} s in all")


if __name__ == "__main__":
    main()
