"""DAgger and BC on CartPole-v1 with the shipped expert: labels to 500, return and time per round.

Protocol (the issue's comparison with the ``imitation`` library): 3 seeds, 10 rounds of 250
expert labels each for DAgger and for BC, the zoo's hyperparameters, evaluation of the learner
after each round on 10 deterministic episodes. Prints per-round tables, the labels each run
needed to reach a mean return of 500, and the process's peak memory.

    python benchmarks/cartpole_dagger.py [--seeds 3] [--rounds 10]
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np
import torch

from dagger_gym.trainers import BC, DAgger


def run(trainer: type, seed: int, rounds: int, rollout_steps: int) -> list[dict[str, float]]:
    model = trainer(
        "MlpPolicy",
        "CartPole-v1",
        rollout_steps=rollout_steps,
        seed=seed,
        n_eval_episodes=10,
        learner_kwargs={"gradient_steps": 500},
    )
    model.learn(rounds * rollout_steps)
    return model.round_history


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--rollout-steps", type=int, default=250)
    args = parser.parse_args()
    torch.set_num_threads(1)
    start = time.perf_counter()
    summary = []
    for name, trainer in (("DAgger", DAgger), ("BC", BC)):
        for seed in range(args.seeds):
            tic = time.perf_counter()
            history = run(trainer, seed, args.rounds, args.rollout_steps)
            wall = time.perf_counter() - tic
            print(f"\n{name}, seed {seed}: {wall:.1f} s")
            print("round  labels  eval return  collect s  update s")
            for row in history:
                print(
                    f"{int(row['round']):>5}  {int(row['expert_labels']):>6}  "
                    f"{row['eval_mean_reward']:>11.1f}  {row['collect_time']:>9.2f}  "
                    f"{row['update_time']:>8.2f}"
                )
            reached = [r["expert_labels"] for r in history if r["eval_mean_reward"] >= 500]
            summary.append((name, seed, int(reached[0]) if reached else None, wall, history))
    total = time.perf_counter() - start
    print(
        "\nalgorithm  seed  labels to reach 500  wall s  mean collect s/round  mean update s/round"
    )
    for name, seed, labels, wall, history in summary:
        collect = np.mean([r["collect_time"] for r in history])
        update = np.mean([r["update_time"] for r in history])
        shown = labels if labels is not None else "never"
        print(
            f"{name:<9}  {seed:>4}  {shown!s:>19}  {wall:>6.1f}  {collect:>20.2f}  {update:>19.2f}"
        )
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"\ntotal wall time {total:.1f} s; peak memory (max RSS of this process) {peak_mb:.0f} MB"
    )


if __name__ == "__main__":
    main()
