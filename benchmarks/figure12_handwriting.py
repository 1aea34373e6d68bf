"""The reference's Figure 12: character accuracy per round on the OCR handwriting data.

Protocol (reference §4.2; Ross, Gordon & Bagnell 2011, §5.3): train on 9 folds, test on the
tenth, over the 10 folds (``--folds`` runs fewer); 20 rounds, each one pass over the training
words in shuffled order; character accuracy of the learner on every word of the test fold
after each round. The methods and their hyperparameters are the zoo's entries for
``DaggerGym/Handwriting-v0`` (only the folds are changed per test fold):

| method | zoo entry |
| --- | --- |
| No structure | ``bc@nostructure``: linear SVM on the 128 pixels |
| Supervised | ``bc``: pixels + previous letter, trained on true previous letters |
| DAgger | ``dagger``: the same features, trained on its own previous predictions |
| SEARN a=1, 0.8, 0.1 | ``searn@alpha1``, ``@alpha0.8``, ``@alpha0.1`` |
| SMILe a=0.1 | ``smile`` |
| DAgger MLP h=2 | ``dagger@mlp``: an MLP on pixels + the last two predicted letters |

Prints the accuracy of each method per round (mean over the folds run), the time per round,
and writes a PNG like Figure 12 (accuracy against round). ``--pass-fraction`` shortens the
rounds (a quarter pass per round makes the 20 rounds about four times cheaper: the exact
Follow-the-Leader refits of the linear learners grow with the aggregated data).

    export DAGGER_GYM_OCR_DATA=../shared/data/ocr_letters.npz
    python benchmarks/figure12_handwriting.py [--folds 9] [--rounds 20] [--pass-fraction 1]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from dagger_gym.envs.handwriting.corpus import load_ocr
from dagger_gym.runs import make_run
from dagger_gym.zoo import load_hyperparams

ENV_ID = "DaggerGym/Handwriting-v0"
METHODS = {
    "No structure": ("bc", "nostructure"),
    "Supervised": ("bc", None),
    "DAgger": ("dagger", None),
    "SEARN a=1": ("searn", "alpha1"),
    "SEARN a=0.8": ("searn", "alpha0.8"),
    "SEARN a=0.1": ("searn", "alpha0.1"),
    "SMILe a=0.1": ("smile", None),
    "DAgger MLP h=2": ("dagger", "mlp"),
}


def run_method(name: str, test_fold: int, rounds: int, chars_per_pass: int) -> list[dict]:
    algo, variant = METHODS[name]
    train_folds = [f for f in range(10) if f != test_fold]
    history = load_hyperparams(algo, ENV_ID, variant=variant)["env_kwargs"]["history"]
    overrides = {
        "env_kwargs": {"history": history, "folds": train_folds},
        "eval_env_kwargs": {"history": history, "folds": [test_fold], "word_order": "sequential"},
        "steps_per_round": chars_per_pass,
        "n_timesteps": rounds * chars_per_pass,
    }
    model, n_timesteps, _ = make_run(algo, ENV_ID, variant, overrides, seed=test_fold)
    model.learn(n_timesteps)
    return model.round_history


def plot(curves: dict[str, np.ndarray], output: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(7, 4.5))
    for name, accuracy in curves.items():
        axes.plot(np.arange(1, len(accuracy) + 1), accuracy, marker="o", markersize=3, label=name)
    axes.set_xlabel("round")
    axes.set_ylabel("test character accuracy")
    axes.set_title("Handwriting recognition (OCR, Taskar et al. 2003), cf. reference Figure 12")
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8)
    figure.tight_layout()
    output.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(output, dpi=110)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folds", type=int, nargs="*", default=list(range(10)))
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--methods", nargs="*", default=list(METHODS))
    parser.add_argument("--pass-fraction", type=float, default=1.0)
    parser.add_argument("--output", default="benchmarks/output/figure12.png")
    args = parser.parse_args()
    torch.set_num_threads(1)
    data = load_ocr()
    curves: dict[str, list[np.ndarray]] = {name: [] for name in args.methods}
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in args.methods}
    for fold in args.folds:
        test_words = data.folds == fold
        chars_per_pass = int(args.pass_fraction * data.word_lengths[~test_words].sum())
        for name in args.methods:
            tic = time.perf_counter()
            history = run_method(name, fold, args.rounds, chars_per_pass)
            curves[name].append(np.array([row["eval_char_accuracy"] for row in history]))
            times[name] += [(row["collect_time"], row["update_time"]) for row in history]
            print(
                f"fold {fold} {name:<15} final {curves[name][-1][-1]:.4f} "
                f"({time.perf_counter() - tic:.0f} s)",
                flush=True,
            )
    mean_curves = {name: np.mean(c, axis=0) for name, c in curves.items()}
    print(
        f"\ncharacter accuracy on the test fold(s) {args.folds}, mean per round "
        f"({args.pass_fraction:g} of a pass over the training words per round)"
    )
    shown = [r for r in (1, 2, 3, 5, 10, 15, 20) if r <= args.rounds]
    print(
        f"{'method':<16}" + "".join(f"  r{r:<5}" for r in shown) + "   best   collect s  update s"
    )
    for name, accuracy in mean_curves.items():
        collect, update = np.mean(times[name], axis=0)
        cells = "".join(f"  {accuracy[r - 1]:.4f}" for r in shown)
        print(f"{name:<16}{cells}   {accuracy.max():.4f}   {collect:>7.2f}  {update:>8.2f}")
    plot(mean_curves, Path(args.output))
    print(f"\nwrote {args.output}")


if __name__ == "__main__":
    main()
