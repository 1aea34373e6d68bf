"""DAgger and BC on CartPole-v1 with the shipped expert: labels to 500, where a round goes.

Protocol (the issue's comparison with the ``imitation`` library): 3 seeds, 10 rounds of 250
expert labels each for DAgger and for BC, the zoo's hyperparameters, evaluation of the learner
after each round on 10 deterministic episodes. Prints per-round tables with the round's time
split into collection, the learner's update, evaluation and the rest (logging, the best
round's snapshot, the callbacks; round 1 also holds ``learn``'s setup), the labels each run
needed to reach a mean return of 500, and the process's peak memory.

Evaluation time is the trainer's ``eval_time`` where its round history has one, else timed by
wrapping ``RoundEvaluator.evaluate``; a round runs from the end of the previous round's
evaluation to the end of its own.

    python benchmarks/cartpole_dagger.py [--seeds 3] [--rounds 10] [--steps-per-round 250]
"""

from __future__ import annotations

import argparse
import contextlib
import resource
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import torch

from dagger_gym.trainers import BC, DAgger
from dagger_gym.trainers.loop.evaluation import RoundEvaluator


@contextlib.contextmanager
def timed_evaluations(ends: list[float], durations: list[float]) -> Iterator[None]:
    """Record when each ``RoundEvaluator.evaluate`` call ends and how long it took."""
    original = RoundEvaluator.evaluate

    def evaluate(self: RoundEvaluator, *args: Any, **kwargs: Any) -> dict[str, float]:
        tic = time.perf_counter()
        stats = original(self, *args, **kwargs)
        ends.append(time.perf_counter())
        durations.append(ends[-1] - tic)
        return stats

    RoundEvaluator.evaluate = evaluate  # type: ignore[method-assign]
    try:
        yield
    finally:
        RoundEvaluator.evaluate = original  # type: ignore[method-assign]


def run(
    trainer: type, seed: int, rounds: int, steps_per_round: int
) -> tuple[list[dict[str, float]], float, float]:
    """One run of ``rounds`` rounds.

    Returns:
        The round history (each row gains ``eval_time`` and ``other_time``), the seconds spent
        building the trainer, and those after the last round's evaluation.
    """
    tic = time.perf_counter()
    model = trainer(
        "MlpPolicy",
        "CartPole-v1",
        steps_per_round=steps_per_round,
        seed=seed,
        n_eval_episodes=10,
        learner_kwargs={"gradient_steps": 500},
    )
    ends: list[float] = []
    durations: list[float] = []
    start = time.perf_counter()
    with timed_evaluations(ends, durations):
        model.learn(rounds * steps_per_round)
    after = time.perf_counter() - ends[-1] if ends else 0.0
    history = model.round_history
    if len(ends) != len(history):
        raise RuntimeError(f"{len(ends)} evaluations timed for {len(history)} rounds.")
    for row, end, previous, duration in zip(history, ends, [start, *ends], durations, strict=False):
        row.setdefault("eval_time", duration)  # the trainer's own figure where it records one
        spent = row["collect_time"] + row["update_time"] + row["eval_time"]
        row["other_time"] = end - previous - spent
    return history, start - tic, after


SPLIT = ("collect_time", "update_time", "eval_time", "other_time")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--steps-per-round", type=int, default=250)
    args = parser.parse_args()
    torch.set_num_threads(1)
    start = time.perf_counter()
    summary = []
    for name, trainer in (("DAgger", DAgger), ("BC", BC)):
        for seed in range(args.seeds):
            tic = time.perf_counter()
            history, setup, after = run(trainer, seed, args.rounds, args.steps_per_round)
            wall = time.perf_counter() - tic
            print(
                f"\n{name}, seed {seed}: {wall:.1f} s ({setup:.1f} s building the trainer, "
                f"{after:.2f} s after the last round)"
            )
            print("round  labels  eval return  collect s  update s  evaluate s  other s")
            for row in history:
                print(
                    f"{int(row['round']):>5}  {int(row['expert_labels']):>6}  "
                    f"{row['eval_mean_reward']:>11.1f}  {row['collect_time']:>9.2f}  "
                    f"{row['update_time']:>8.2f}  {row['eval_time']:>10.2f}  "
                    f"{row['other_time']:>7.2f}"
                )
            reached = [r["expert_labels"] for r in history if r["eval_mean_reward"] >= 500]
            summary.append((name, seed, int(reached[0]) if reached else None, wall, history))
    total = time.perf_counter() - start
    print(
        "\nalgorithm  seed  labels to reach 500  wall s  "
        "per round: collect s  update s  evaluate s  other s"
    )
    for name, seed, labels, wall, history in summary:
        means = [np.mean([r[key] for r in history]) for key in SPLIT]
        shown = labels if labels is not None else "never"
        print(
            f"{name:<9}  {seed:>4}  {shown!s:>19}  {wall:>6.1f}  "
            f"{means[0]:>20.2f}  {means[1]:>8.2f}  {means[2]:>10.2f}  {means[3]:>7.2f}"
        )
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"\ntotal wall time {total:.1f} s; peak memory (max RSS of this process) {peak_mb:.0f} MB"
    )


if __name__ == "__main__":
    main()
