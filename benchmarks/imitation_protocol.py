"""The ``imitation`` library's DAgger on CartPole-v1, on the protocol of ``default_speed.py``.

Runs in a Python that has ``imitation`` (HumanCompatibleAI/imitation) installed, and imports
nothing of dagger-gym (``imitation`` 1.0.1 pins Gymnasium 0.29 and SB3 2.2, which dagger-gym
does not run on), so it lives in its own venv; ``default_speed.py`` starts it there.

Per seed, with imitation's defaults everywhere the protocol does not fix a number:
``SimpleDAggerTrainer`` (its default beta schedule, ``LinearBetaSchedule(15)``) around a
``bc.BC`` trainer (its default ``FeedForward32Policy``, batch size 32, and DAgger's default of 4
epochs over the whole dataset each round, with its default rollout logging), on one
CartPole-v1 env from ``imitation.util.util.make_vec_env``; ``--rounds`` calls of
``train(steps, rollout_round_min_episodes=1, rollout_round_min_timesteps=steps)`` (one round
each: at least ``steps`` labels, whole episodes), each followed by SB3's ``evaluate_policy``
on ``--eval-episodes`` deterministic episodes of one evaluation env (``--eval-envs``). The
expert is dagger-gym's ``CartPoleExpert`` (push right iff ``K . x > 0``, ``K = (0.5, 1, 10,
2)``), restated here as an SB3 policy.

Prints one JSON line: the wall and CPU seconds of each seed, its labels and evaluations, and
the process's peak RSS.

    /path/to/imitation-venv/bin/python benchmarks/imitation_protocol.py [--seeds 3]
        [--rounds 10] [--steps 500] [--eval-episodes 10] [--eval-envs 1]
"""

from __future__ import annotations

import argparse
import json
import resource
import tempfile
import time
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from imitation.algorithms import bc
from imitation.algorithms.dagger import SimpleDAggerTrainer
from imitation.util.util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.policies import BasePolicy

GAIN = (0.5, 1.0, 10.0, 2.0)
"""dagger-gym's CartPoleExpert gain."""


class CartPoleExpertPolicy(BasePolicy):
    """dagger-gym's CartPole expert as an SB3 policy (what ``SimpleDAggerTrainer`` takes)."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space) -> None:
        super().__init__(observation_space, action_space)
        self.register_buffer("gain", torch.tensor(GAIN, dtype=torch.float32))

    def _predict(self, observation: torch.Tensor, deterministic: bool = False) -> torch.Tensor:
        return (observation.float() @ self.gain > 0).long()


def one_seed(seed: int, rounds: int, steps: int, eval_episodes: int, eval_envs: int) -> dict:
    rng = np.random.default_rng(seed)
    tic, cpu = time.perf_counter(), time.process_time()
    venv = make_vec_env("CartPole-v1", rng=rng, n_envs=1)
    eval_venv = make_vec_env(
        "CartPole-v1", rng=np.random.default_rng(seed + 10_000), n_envs=eval_envs
    )
    expert = CartPoleExpertPolicy(venv.observation_space, venv.action_space)
    trainer = bc.BC(
        observation_space=venv.observation_space, action_space=venv.action_space, rng=rng
    )
    returns: list[float] = []
    with tempfile.TemporaryDirectory(prefix="imitation_dagger_") as scratch:
        dagger = SimpleDAggerTrainer(
            venv=venv, scratch_dir=scratch, expert_policy=expert, bc_trainer=trainer, rng=rng
        )
        for _ in range(rounds):
            dagger.train(steps, rollout_round_min_episodes=1, rollout_round_min_timesteps=steps)
            mean, _ = evaluate_policy(dagger.policy, eval_venv, n_eval_episodes=eval_episodes)
            returns.append(float(mean))
        labels = int(sum(len(demo.acts) for demo in dagger._all_demos))  # obs has one more
    return {
        "seconds": time.perf_counter() - tic,
        "cpu": time.process_time() - cpu,
        "labels": labels,
        "returns": returns,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--eval-envs", type=int, default=1)
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: its default)")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    runs: list[dict[str, Any]] = [
        one_seed(seed, args.rounds, args.steps, args.eval_episodes, args.eval_envs)
        for seed in range(args.seeds)
    ]
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"runs": runs, "peak_mib": peak}))


if __name__ == "__main__":
    main()
