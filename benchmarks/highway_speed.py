"""Speed of ``DaggerGym/Highway-v0`` beside CartPole-v1, and the IDM/MOBIL expert's collisions.

Prints steps per second, with random actions, of Gymnasium's CartPole-v1, of highway-env's own
``highway-fast-v0`` (its fastest registered configuration, through ``gymnasium.make``), and of
``DaggerGym/Highway-v0`` (the same simulation with a numpy kinematics observation) without and
with the expert's label at every step (``QueryExpert`` with ``expert="env"``, as the trainers
label), each also as a fraction of CartPole's rate measured in the same run, since shared
machines are noisy. Then the cost of a ``get_state``/``set_state`` pair, and the expert
driving ``--episodes`` whole episodes (seeds 0, 1, ...): collisions per 100 episodes (each
collision ends an episode), with a 95% Wilson interval, and the mean speed.
Times are CPU time of this process (``time.process_time``), the best of ``--repeats`` runs.

    python benchmarks/highway_speed.py [--steps 300] [--repeats 3] [--episodes 100]
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from typing import Any

import gymnasium as gym
import numpy as np

from dagger_gym.envs.highway import registration
from dagger_gym.extras import MissingExtraError, require_extra
from dagger_gym.wrappers import QueryExpert

ENV_ID = "DaggerGym/Highway-v0"
NEEDS = 'highway-env is the [highway] extra: pip install "dagger-gym[highway]".'


def steps_per_second(env: gym.Env[Any, Any], steps: int, repeats: int) -> float:
    """The best of ``repeats`` runs of ``steps`` random-action steps, in CPU time."""
    env.action_space.seed(0)
    best = math.inf
    for repeat in range(repeats):
        env.reset(seed=repeat)
        start = time.process_time()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()
        best = min(best, time.process_time() - start)
    return steps / best


def clone_milliseconds(env: gym.Env[Any, Any], repeats: int = 50) -> float:
    env.reset(seed=0)
    start = time.process_time()
    for _ in range(repeats):
        env.unwrapped.set_state(env.unwrapped.get_state())
    return (time.process_time() - start) / repeats * 1e3


def expert_episodes(env: gym.Env[Any, Any], episodes: int) -> tuple[int, float, float]:
    """Collisions, mean speed and CPU seconds of the expert driving ``episodes`` episodes."""
    collisions, speeds = 0, []
    start = time.process_time()
    for seed in range(episodes):
        env.reset(seed=seed)
        while True:
            _, _, terminated, truncated, info = env.step(env.unwrapped.expert_action())
            if terminated or truncated:
                break
        collisions += int(info["task_metrics"]["collisions"])
        speeds.append(info["task_metrics"]["mean_speed"])
    return collisions, float(np.mean(speeds)), time.process_time() - start


def wilson(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """The 95% Wilson score interval of a binomial proportion."""
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials**2)) / (1 + z * z / trials)
    return max(0.0, centre - half), min(1.0, centre + half)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog=NEEDS,
        formatter_class=argparse.RawDescriptionHelpFormatter,  # the pip line unbroken
    )
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    try:
        require_extra("highway", "this benchmark")  # its import registers highway-fast-v0
    except MissingExtraError as error:
        parser.exit(2, f"{parser.prog}: error: {error}\n")
    registration.register()
    warnings.filterwarnings("ignore", module="gymnasium")  # highway-env's checker warnings

    cartpole = steps_per_second(gym.make("CartPole-v1"), 20_000, args.repeats)
    envs = {
        "highway-fast-v0 (highway-env)": gym.make("highway-fast-v0"),
        ENV_ID: gym.make(ENV_ID),
        f"{ENV_ID} + expert label": QueryExpert(gym.make(ENV_ID), "env"),
    }
    rates = {"CartPole-v1": cartpole}
    rates.update(
        {name: steps_per_second(env, args.steps, args.repeats) for name, env in envs.items()}
    )
    print(f"{'env (random actions)':<40} {'steps/s':>10} {'x CartPole':>11}")
    for name, rate in rates.items():
        print(f"{name:<40} {rate:>10,.0f} {rate / cartpole:>11.5f}")
    print(f"\nget_state + set_state: {clone_milliseconds(gym.make(ENV_ID)):.2f} ms")

    collisions, mean_speed, seconds = expert_episodes(gym.make(ENV_ID), args.episodes)
    low, high = wilson(collisions, args.episodes)
    per_100 = 100 * collisions / args.episodes
    print(
        f"\nIDM/MOBIL expert over {args.episodes} episodes (seeds 0-{args.episodes - 1}, "
        f"{seconds:.0f} s CPU): {collisions} collisions = {per_100:.1f} per 100 episodes "
        f"(95% interval {100 * low:.1f}-{100 * high:.1f}), mean speed {mean_speed:.2f} m/s"
    )


if __name__ == "__main__":
    main()
