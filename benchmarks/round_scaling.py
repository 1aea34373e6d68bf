"""Update time of each of 25 DAgger rounds on CartPole-v1: warm-started FTL against plain FTL.

Warm-started Follow-the-Leader (the default learner) takes a fixed number of gradient steps per
round, so its update time stays flat as the aggregated dataset grows; Follow-the-Leader refits
from fresh weights on all of D (10 epochs), so its update time grows linearly with |D| and a
run's total cost quadratically. 500 labels per round: 12,500 labels after 25 rounds.

    python benchmarks/round_scaling.py [--rounds 25] [--steps-per-round 500]
"""

from __future__ import annotations

import argparse

import torch

from dagger_gym.trainers import DAgger


def update_times(
    learner: str, learner_kwargs: dict, rounds: int, steps_per_round: int
) -> list[float]:
    model = DAgger(
        "MlpPolicy",
        "CartPole-v1",
        steps_per_round=steps_per_round,
        learner=learner,
        learner_kwargs=learner_kwargs,
        n_eval_episodes=0,
        seed=0,
    )
    model.learn(rounds * steps_per_round)
    return [row["update_time"] for row in model.round_history]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=25)
    parser.add_argument("--steps-per-round", type=int, default=500)
    args = parser.parse_args()
    torch.set_num_threads(1)
    warm = update_times("warm_ftl", {"gradient_steps": 500}, args.rounds, args.steps_per_round)
    ftl = update_times("ftl", {"n_epochs": 10}, args.rounds, args.steps_per_round)
    print("round  labels  warm_ftl update s  ftl update s")
    for i, (a, b) in enumerate(zip(warm, ftl, strict=True), start=1):
        print(f"{i:>5}  {i * args.steps_per_round:>6}  {a:>17.3f}  {b:>12.3f}")
    print(f"total  {'':>6}  {sum(warm):>17.2f}  {sum(ftl):>12.2f}")


if __name__ == "__main__":
    main()
