"""OCR words as chains: bidirectional inference machines by DAgger against the sequential DAgger.

Reference §4.2: the handwriting task of Figure 12 labels a word left to right, each letter
seeing the previous prediction (sequential DAgger: 0.855 in the reference, 0.845 on fold 9 and
0.857 on fold 0 in ``benchmarks/figure12_handwriting.py``'s quarter-pass protocol, 0.856 over
the 10 folds with full passes, README). Here each word is a chain graph
(:meth:`~dagger_gym.structured.Graph.chain`) and an inference machine passes messages both ways,
so every letter sees both neighbours' predictions; trained by DAgger (Algorithm 4.2) with the
logistic linear classifier on the 128 pixels and the two aggregated messages (one per
direction), warm-started Follow-the-Leader as in Figure 12 (2,000 minibatch steps a round).

The folds: train on the 9 others, test on ``--folds``; the best iteration is chosen on the
training words (Algorithm 4.2: "on training or validation graphs"), since the sequential
baseline had no validation fold either. All the words of a fold are one graph
(:meth:`~dagger_gym.structured.Graph.union`), so a pass is one batched step. Prints character
accuracy per machine and fold, and the no-context classifier (the same learner, no messages).

    export DAGGER_GYM_OCR_DATA=../shared/data/ocr_letters.npz
    python benchmarks/ocr_inference_machine.py [--folds 9 0] [--iterations 8] [--passes 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from dagger_gym.envs.handwriting.corpus import load_ocr
from dagger_gym.envs.handwriting.corpus.ocr import OCRData
from dagger_gym.learners import WarmStartFTL
from dagger_gym.structured import (
    Graph,
    GraphSplits,
    InferenceMachine,
    evaluate,
    input_size,
    make_classifier,
)
from dagger_gym.trainers import StructuredDAgger

N_CLASSES = 26
SEQUENTIAL = {9: 0.845, 0: 0.857}
"""Sequential DAgger's accuracy on these test folds (README, Figure 12's quarter-pass runs)."""


def chains(data: OCRData, folds: list[int], context: bool = True) -> Graph:
    """The words of ``folds`` as one graph of chains (no edges at all without ``context``)."""
    subset = data.select(folds)
    graphs = []
    for word in range(subset.n_words):
        letters = subset.word_range(word)
        features = subset.pixel_rows[letters]
        labels = subset.labels[letters]
        if context:
            graphs.append(Graph.chain(features, N_CLASSES, labels))
        else:
            empty = np.zeros(0, np.int64)
            graphs.append(Graph(features, empty, empty, N_CLASSES, labels, n_edge_types=2))
    return Graph.union(graphs)[0]


def run(data: OCRData, test_fold: int, args: argparse.Namespace) -> dict[str, float]:
    train_folds = [f for f in range(10) if f != test_fold]
    out: dict[str, float] = {}
    for name, messages, context in (
        ("no context", "mean_field", False),
        ("BPIM-D", "bp", True),
        ("MFIM", "mean_field", True),
    ):
        train, test = chains(data, train_folds, context), chains(data, [test_fold], context)
        width = input_size(128, N_CLASSES, 2)
        classifier = make_classifier("linear", width, N_CLASSES, seed=args.seed, l2=1e-6)
        passes = args.passes if context else 1
        machine = InferenceMachine(classifier, N_CLASSES, 2, messages, n_passes=passes)
        tic = time.perf_counter()
        learner = WarmStartFTL(gradient_steps=2000, batch_size=256)
        model = StructuredDAgger(
            machine,
            GraphSplits([train], [train]),
            learner,
            rows_per_pass=args.rows_per_pass,
            metric="accuracy",
            seed=args.seed,
        )
        model.learn(args.iterations)  # no context: the same steps on the same rows
        accuracy = evaluate(machine, [test])["accuracy"]
        out[name] = accuracy
        print(
            f"  fold {test_fold} {name:<10} accuracy {accuracy:.3f} (best iteration "
            f"{model.best_round}, {time.perf_counter() - tic:.0f} s)",
            flush=True,
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folds", type=int, nargs="+", default=[9, 0])
    parser.add_argument("--iterations", type=int, default=8)
    parser.add_argument("--passes", type=int, default=3)
    parser.add_argument("--rows-per-pass", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--data", default=None, help="ocr_letters.npz (or DAGGER_GYM_OCR_DATA)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    data = load_ocr(args.data)
    results = {fold: run(data, fold, args) for fold in args.folds}
    names = list(next(iter(results.values())))
    print(f"\ncharacter accuracy on the test fold ({args.iterations} DAgger iterations)")
    print(f"{'fold':<6}" + "".join(f"{n:>12}" for n in names) + f"{'sequential':>12}")
    for fold, row in results.items():
        sequential = f"{SEQUENTIAL[fold]:>12.3f}" if fold in SEQUENTIAL else f"{'-':>12}"
        print(f"{fold:<6}" + "".join(f"{row[n]:>12.3f}" for n in names) + sequential)
    means = [np.mean([row[n] for row in results.values()]) for n in names]
    print(f"{'mean':<6}" + "".join(f"{m:>12.3f}" for m in means) + f"{0.855:>12.3f} (reference)")


if __name__ == "__main__":
    main()
