"""Compounding errors: supervised imitation against DAgger, SEARN and SMILe at equal labels.

The task (defined here, registered as ``DaggerGymBench/Drift-v0``): a car on a lane, position
x in -20..20, pushed one cell to the right by a crosswind with probability 0.4 at every step.
Actions: steer left, keep, steer right (x moves by -1, 0, +1 before the wind). The observation
is the one-hot of a noisy reading of x (off by one cell with probability 0.15 each way; 41
cells), so a policy knows nothing about cells it never saw and even a perfect learner errs
now and then; the reward is 1 per step within one cell of the centre; 200 steps. The expert
reads the true x and steers toward the centre. Supervised learning (BC) only ever sees the
few cells the expert visits, so its mistakes take it to cells where it acts at random and it
drifts away: the T^2 epsilon compounding of §4.1. DAgger, SEARN and SMILe train on the
states their own policies reach.

Every method gets the same expert labels (rounds x steps_per_round); SEARN (alpha 0.4)
estimates the cost-to-go of the 3 actions by rollouts of its current policy over the next 20
steps; SMILe mixes with alpha 0.3 (0.1, the reference's choice for Super Mario, needs more
rounds than this budget gives: with 8 rounds it is barely above supervised). The
table prints the mean return of the returned policy (100 deterministic episodes, 3 seeds)
and the wall time per round, collection and update apart.

    python benchmarks/compounding_errors.py [--seeds 3] [--rounds 8] [--steps-per-round 125]
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.evaluation import evaluate_policy

from dagger_gym.experts import EnvExpert
from dagger_gym.trainers import BC, SEARN, DAgger, SMILe

ENV_ID = "DaggerGymBench/Drift-v0"
HALF_WIDTH = 20


class DriftEnv(gym.Env):
    """A lane with a crosswind; see the module docstring."""

    metadata = {"render_modes": []}

    def __init__(self, wind: float = 0.4) -> None:
        self.observation_space = gym.spaces.Box(0.0, 1.0, (2 * HALF_WIDTH + 1,), dtype=np.float32)
        self.action_space = gym.spaces.Discrete(3)
        self.wind = wind
        self.x = 0

    def _obs(self) -> np.ndarray:
        reading = self.x + int(self.np_random.choice([-1, 0, 1], p=[0.15, 0.7, 0.15]))
        obs = np.zeros(2 * HALF_WIDTH + 1, dtype=np.float32)
        obs[int(np.clip(reading, -HALF_WIDTH, HALF_WIDTH)) + HALF_WIDTH] = 1.0
        return obs

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.x = int(self.np_random.integers(-1, 2))
        return self._obs(), {}

    def step(self, action: Any):
        gust = int(self.np_random.random() < self.wind)
        self.x = int(np.clip(self.x + int(action) - 1 + gust, -HALF_WIDTH, HALF_WIDTH))
        reward = float(abs(self.x) <= 1)
        return self._obs(), reward, False, False, {}

    def expert_action(self) -> int:
        return 0 if self.x >= 0 else 2

    def get_state(self) -> tuple[int, dict]:
        return self.x, self.np_random.bit_generator.state

    def set_state(self, state: tuple[int, dict]) -> None:
        self.x = state[0]
        self.np_random.bit_generator.state = state[1]


def make_trainer(name: str, seed: int, steps_per_round: int) -> Any:
    common = {
        "steps_per_round": steps_per_round,
        "seed": seed,
        "n_eval_episodes": 0,
        "expert": EnvExpert(gym.spaces.Discrete(3)),
        "learner_kwargs": {"gradient_steps": 300},
    }
    if name == "Supervised":
        return BC("MlpPolicy", ENV_ID, **common)
    if name == "DAgger":
        return DAgger("MlpPolicy", ENV_ID, **common)
    if name == "SMILe":
        return SMILe("MlpPolicy", ENV_ID, alpha=0.3, **common)
    return SEARN(
        "MlpPolicy", ENV_ID, alpha=0.4, cost_estimate="rollout", rollout_horizon=20, **common
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=8)
    parser.add_argument("--steps-per-round", type=int, default=125)
    args = parser.parse_args()
    torch.set_num_threads(1)
    gym.register(ENV_ID, entry_point=DriftEnv, max_episode_steps=200)
    labels = args.rounds * args.steps_per_round
    expert_env = gym.make(ENV_ID)
    expert_env.reset(seed=0)
    expert_returns = []
    for _ in range(100):
        expert_env.reset()
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = expert_env.step(
                expert_env.unwrapped.expert_action()
            )
            total, done = total + reward, terminated or truncated
        expert_returns.append(total)
    print(f"task {ENV_ID}: expert mean return {np.mean(expert_returns):.1f} / 200")
    print(f"{labels} expert labels per method ({args.rounds} rounds x {args.steps_per_round})\n")
    print("method      return (mean +/- std over seeds)  collect s/round  update s/round")
    for name in ("Supervised", "DAgger", "SEARN", "SMILe"):
        returns, collect, update = [], [], []
        for seed in range(args.seeds):
            model = make_trainer(name, seed, args.steps_per_round).learn(labels)
            assert len(model.dataset) == labels
            env = gym.make(ENV_ID)
            env.reset(seed=10_000 + seed)
            mean, _ = evaluate_policy(model, env, n_eval_episodes=100, deterministic=True)
            returns.append(mean)
            collect += [row["collect_time"] for row in model.round_history]
            update += [row["update_time"] for row in model.round_history]
        print(
            f"{name:<10}  {np.mean(returns):>14.1f} +/- {np.std(returns):<4.1f}"
            f"            {np.mean(collect):>15.2f}  {np.mean(update):>14.2f}"
        )


if __name__ == "__main__":
    tic = time.perf_counter()
    main()
    print(f"\nwall time {time.perf_counter() - tic:.0f} s")
