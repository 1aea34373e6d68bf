"""The reference's Figure 8: distance per stage on the platformer against expert labels collected.

The reference (Ross, Gordon & Bagnell, AISTATS 2011, §5.2, Figure 8) trains one linear SVM per
button of Super Mario Bros on difficulty-1 random stages, 20 rounds of 5,000 samples, and plots
the average distance per stage of D0, D0.5, D0.9 (DAgger with beta_i = p^(i-1)), SEARN alpha 1
and 0.4, SMILe alpha 0.1 and supervised learning. The methods and their hyperparameters are the
zoo's entries for ``DaggerGym/Platformer-v0``:

| method | zoo entry |
| --- | --- |
| Supervised | ``bc`` |
| SMILe a=0.1 | ``smile`` |
| SEARN a=1, a=0.4 | ``searn@alpha1``, ``searn@alpha0.4`` (``discrete_buttons``: the 8 button
  combinations the planner searches; the cheap 0/1 costs, ``cost_estimate="expert"``) |
| D0, D0.5, D0.9 | ``dagger``, ``dagger@d05``, ``dagger@d09`` |

Every entry plays the env with ``enemy_features=True``: the reference's features plus the
nearest enemy's bits (``benchmarks/platformer_failures.py`` measures why).

The policy: the reference's, one linear SVM per button. ``--policy mlp`` runs the zoo's
``@mlp`` variants instead (``@d05-mlp``, ..., an MLP of 128x128 on the same features, the same
protocol) and writes ``docs/figure8_platformer_mlp.png``: DAgger does no better with it (D0
3,460 against the linear 3,497, the mean of the last 5 rounds), supervised learning does
(2,854 against 2,310), so the richer class narrows the gap the figure is about.

Protocol, the reference's: ``--rounds`` (20) rounds of ``--samples`` (5,000) expert labels,
100,000 per run, ``--seeds`` (3) seeds, 8 stages played side by side (the zoo's ``n_envs``),
and the learner evaluated after every round on ``--stages`` (40) held-out stages:
episode ``k`` of seed ``s`` is ``reset(seed=10_000 + s + k)``, the same stages every round and
for every method. The expert's level is the planner's mean distance on the same stages. Runs go
to a pool of ``--workers`` processes (2), one run per process, so the planner labels in
parallel while every run stays bit-exact under its seed (a run never shares an env or a random
generator with another).

Prints the mean distance per round with a 95% interval over seeds (Student t) and the mean of
the last 5 rounds (a single round's 40 stages are noisy: a stage is finished or lost), and
writes the PNG (distance against expert labels collected, mean and 95% band, the expert as a
line).

    python benchmarks/figure8_platformer.py [--policy linear|mlp] [--rounds 20] [--samples 5000]
        [--seeds 0 1 2] [--stages 40]
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from seeds import interval  # benchmarks/ is on the path

ENV_ID = "DaggerGym/Platformer-v0"
METHODS: dict[str, tuple[str, str | None]] = {
    "Supervised": ("bc", None),
    "SMILe a=0.1": ("smile", None),
    "SEARN a=1": ("searn", "alpha1"),
    "SEARN a=0.4": ("searn", "alpha0.4"),
    "D0": ("dagger", None),
    "D0.5": ("dagger", "d05"),
    "D0.9": ("dagger", "d09"),
}
EVAL_SEED = 10_000
"""The trainers' evaluation seed offset: episode k of a run with seed s is reset with 10_000+s+k."""


def run_method(job: tuple[str, int, int, int, int, str]) -> dict[str, Any]:
    """One (method, seed) run; returns its per-round labels, distances and times."""
    import torch

    from dagger_gym.runs import make_run

    torch.set_num_threads(1)
    name, seed, rounds, samples, stages, policy = job
    algo, variant = METHODS[name]
    if policy == "mlp":  # the zoo's MLP variant of each entry: @mlp, @d05-mlp, @alpha1-mlp, ...
        variant = f"{variant}-mlp" if variant else "mlp"
    overrides = {"steps_per_round": samples, "n_timesteps": rounds * samples}
    overrides["n_eval_episodes"] = stages
    start = time.perf_counter()
    model, n_timesteps, _ = make_run(algo, ENV_ID, variant, overrides, seed=seed)
    model.learn(n_timesteps)
    history = model.round_history
    return {
        "name": name,
        "seed": seed,
        "labels": [row["expert_labels"] for row in history],
        "distance": [row["eval_distance"] for row in history],
        "finished": [row["eval_finished"] for row in history],
        "seconds": time.perf_counter() - start,
    }


def expert_level(seeds: list[int], stages: int) -> tuple[float, float]:
    """The planner's mean distance and fraction finished on the evaluation stages of ``seeds``."""
    import dagger_gym  # noqa: F401  (registers the ids)

    env = gym.make(ENV_ID).unwrapped
    distances, finished = [], []
    for seed in seeds:
        for k in range(stages):
            env.reset(seed=EVAL_SEED + seed + k)
            done = False
            while not done:
                _, _, terminated, truncated, info = env.step(env.expert_action())
                done = terminated or truncated
            distances.append(info["distance"])
            finished.append(info["finished"])
    return float(np.mean(distances)), float(np.mean(finished))


def plot(
    curves: dict[str, tuple[np.ndarray, np.ndarray]],
    labels: np.ndarray,
    expert: float,
    output: Path,
    policy: str = "linear",
) -> None:
    """Distance per stage against expert labels collected, mean and 95% band per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(7.5, 4.8))
    for name, (mean, half) in curves.items():
        style = "-" if name.startswith("D") else "--"
        (line,) = axes.plot(labels, mean, style, marker="o", markersize=3, label=name)
        axes.fill_between(labels, mean - half, mean + half, color=line.get_color(), alpha=0.15)
    axes.axhline(expert, color="black", linestyle=":", label="Expert (planner)")
    axes.set_xlabel("expert labels collected")
    axes.set_ylabel("average distance per stage")
    learner = "an MLP" if policy == "mlp" else "a linear SVM per button (the reference's)"
    axes.set_title(f"Platformer, cf. reference Figure 8 (Mario): {learner}", fontsize=10)
    axes.set_ylim(bottom=0)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8, loc="lower right", ncol=2)
    figure.tight_layout()
    output.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(output, dpi=110)
    plt.close(figure)


def main() -> None:
    """Run every method on every seed, print the table, write the PNG."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--policy", choices=("linear", "mlp"), default="linear", help="the zoo's SVMs or @mlp"
    )
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--samples", type=int, default=5000, help="expert labels per round")
    parser.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2])
    parser.add_argument("--stages", type=int, default=40, help="held-out evaluation stages")
    parser.add_argument("--methods", nargs="*", default=list(METHODS), choices=list(METHODS))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--output", default=None, help="default: docs/figure8_platformer*.png")
    args = parser.parse_args()
    suffix = "" if args.policy == "linear" else "_mlp"
    output = Path(args.output or f"docs/figure8_platformer{suffix}.png")
    tic = time.perf_counter()
    jobs = [
        (m, s, args.rounds, args.samples, args.stages, args.policy)
        for m in args.methods
        for s in args.seeds
    ]
    results: dict[str, list[dict[str, Any]]] = {name: [] for name in args.methods}
    with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
        for result in pool.imap_unordered(run_method, jobs):
            results[result["name"]].append(result)
            print(
                f"{result['name']:<12} seed {result['seed']}: final distance "
                f"{result['distance'][-1]:7.1f} ({result['seconds']:.0f} s)",
                flush=True,
            )
    expert, expert_finished = expert_level(args.seeds, args.stages)
    labels = np.array(results[args.methods[0]][0]["labels"])
    curves = {}
    for name in args.methods:
        runs = sorted(results[name], key=lambda r: r["seed"])
        curves[name] = interval(np.array([r["distance"] for r in runs]))
    shown = sorted({1, 2, 4, args.rounds // 2, args.rounds} & set(range(1, args.rounds + 1)))
    print(
        f"\naverage distance per stage (of {gym.make(ENV_ID).unwrapped.stage_length}) on "
        f"{args.stages} held-out stages x {len(args.seeds)} seeds, mean +- 95% interval; "
        f"{args.samples} labels per round; policy {args.policy}"
    )
    last = min(5, args.rounds)
    print(
        f"{'method':<12}"
        + "".join(f"  {f'r{r} ({labels[r - 1]})':>14}" for r in shown)
        + f"  {f'last {last} rounds':>20}  finished"
    )
    for name, (mean, half) in curves.items():
        cells = "".join(f"  {mean[r - 1]:7.0f} +-{half[r - 1]:4.0f}" for r in shown)
        tail = np.mean([r["distance"][-last:] for r in results[name]])
        finished = np.mean([r["finished"][-last:] for r in results[name]])
        print(f"{name:<12}{cells}  {tail:7.0f} ({tail / expert:4.0%} of expert)  {finished:.2f}")
    print(f"{'Expert':<12}  {expert:7.0f}   finished {expert_finished:.2f}")
    plot(curves, labels, expert, output, args.policy)
    print(f"\nwrote {output}; wall time {time.perf_counter() - tic:.0f} s")


if __name__ == "__main__":
    main()
