"""OptimisticSysID (reference Algorithms 5.1-5.2, UCRL2-style) on ``DaggerGym/RiverSwim-v0``.

Runs ``--seeds`` seeds of ``--steps`` steps each and prints, at log-spaced step counts, the
cumulative regret ``sum_t C(s_t, a_t) - t g*`` against the optimal average cost g* (mean, min
and max over seeds) and the noise-free *gap regret*
``sum_t [C(s_t, a_t) + P h*(s_t, a_t) - h*(s_t) - g*]``, the optimal policy's advantage over
the actions taken, each term >= 0 (the regret minus a martingale and a bounded bias term).
Then the growth exponent of each (the log-log slope of the mean over the second half of the
log-spaced checkpoints: 1 is linear, 0 logarithmic), and the average cost over the run's
second half and of the certainty-equivalent policy at the end, against g*, the uniform policy
and the bank policy.

    python benchmarks/optimistic_riverswim.py [--steps 200000] [--seeds 5] [--radius-scale 1]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from dagger_gym.control.mdp import policy_average_cost
from dagger_gym.envs.mdp import registration
from dagger_gym.trainers.sysid.optimistic import OptimisticSysID

registration.register()


def run(
    seed: int, steps: int, radius_scale: float
) -> tuple[OptimisticSysID, np.ndarray, np.ndarray]:
    model = OptimisticSysID(
        gym.make("DaggerGym/RiverSwim-v0"), seed=seed, radius_scale=radius_scale
    ).learn(steps)
    env = model.env.unwrapped
    g, h = env.optimal_average_cost, env.optimal_bias
    regret = np.cumsum(np.asarray(model.step_costs) - g)
    gap = env.cost_matrix + env.transition_matrix @ h - h[:, None] - g
    visited = np.asarray(model.visited)
    return model, regret, np.cumsum(gap[visited[:, 0], visited[:, 1]])


def slope(checkpoints: np.ndarray, values: np.ndarray) -> float:
    """Least-squares slope of log(values) on log(checkpoints) over the second half."""
    half = len(checkpoints) // 2
    x, y = np.log(checkpoints[half:]), np.log(np.maximum(values[half:], 1e-9))
    return float(np.polyfit(x, y, 1)[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--radius-scale", type=float, default=1.0)
    args = parser.parse_args()
    tic = time.perf_counter()
    runs = [run(seed, args.steps, args.radius_scale) for seed in range(args.seeds)]
    elapsed = time.perf_counter() - tic
    env = runs[0][0].env.unwrapped
    checkpoints = np.unique(np.geomspace(100, args.steps, 20).astype(int))
    regrets = np.array([r[1][checkpoints - 1] for r in runs])
    gaps = np.array([r[2][checkpoints - 1] for r in runs])
    print(
        f"OptimisticSysID on RiverSwim-v0: {args.seeds} seeds x {args.steps} steps, "
        f"radius_scale {args.radius_scale}, {elapsed:.1f} s"
    )
    header = ("steps", "regret mean", "min", "max", "gap regret", "min", "max")
    print(" ".join(f"{name:>11}" for name in header))
    for i, t in enumerate(checkpoints):
        row = (regrets[:, i].mean(), regrets[:, i].min(), regrets[:, i].max())
        row += (gaps[:, i].mean(), gaps[:, i].min(), gaps[:, i].max())
        print(f"{t:>11} " + " ".join(f"{value:>11.1f}" for value in row))
    print(
        "growth exponent (log-log slope of the mean, second half of the checkpoints): regret "
        f"{slope(checkpoints, regrets.mean(0)):.2f}, gap regret "
        f"{slope(checkpoints, gaps.mean(0)):.2f}"
    )
    half = args.steps // 2
    second_half = np.array([np.mean(m.step_costs[half:]) for m, _, _ in runs])
    P, C = env.transition_matrix, env.cost_matrix
    final = np.array([policy_average_cost(P, C, m.certainty_equivalent_policy()) for m, *_ in runs])
    print(
        f"optimal average cost g* {env.optimal_average_cost:.5f}; uniform policy "
        f"{env.uniform_average_cost:.5f}; bank policy (always left) {C[0, 0]:.5f}"
    )
    print(
        f"average cost over the second half: mean {second_half.mean():.5f} "
        f"(min {second_half.min():.5f}, max {second_half.max():.5f})"
    )
    n_optimal = int(np.sum(np.isclose(final, env.optimal_average_cost)))
    print(
        f"certainty-equivalent policy at the end: mean average cost {final.mean():.5f}, "
        f"{n_optimal}/{args.seeds} optimal"
    )
    rounds = [len(m.round_history) for m, _, _ in runs]
    print(f"rounds (doubling epochs): {min(rounds)}-{max(rounds)}")


if __name__ == "__main__":
    main()
