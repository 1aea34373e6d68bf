"""Steps per second of the Fetch tasks beside CartPole-v1 and gymnasium-robotics, and the experts.

Prints, measured in this one process: a raw CartPole-v1 (unwrapped) with alternating actions;
for each of Reach, Push and PickAndPlace, gymnasium-robotics' own ``Fetch*-v4`` (through
``gymnasium.make``) with random actions, ``DaggerGym/Fetch*-v0`` (through ``gymnasium.make``)
with the same random actions, and inside ``QueryExpert`` (``expert="env"``: the expert's label
at every step, as the trainers collect) acting with that label; each one's ratio to CartPole
and to gymnasium-robotics' own rate (the figures to compare, since shared machines are noisy).
Times are CPU time of this process (``time.process_time``), the best of ``--repeats``. Then a
``get_state``/``set_state`` pair's cost, and each expert's success (``task_metrics["success"]``,
the last step's ``is_success``) over ``--episodes`` seeds (0, 1, ...), with a 95% Wilson
interval. ``--frame PATH`` also saves a frame of the pick-and-place expert holding the block
(offscreen: set ``MUJOCO_GL=egl`` or ``osmesa``).

    MUJOCO_GL=egl python benchmarks/fetch_speed.py [--steps 2000] [--repeats 3] [--episodes 100]
        [--frame docs/frame_fetchpickandplace.png]
"""

from __future__ import annotations

import argparse
import math
import time

import gymnasium as gym
import numpy as np
from timing import (  # benchmarks/ is on the path
    best_rate,
    with_actions,
    with_query_expert,
)

from dagger_gym.envs.fetch import registration
from dagger_gym.extras import MissingExtraError, require_extra
from dagger_gym.wrappers import QueryExpert

TASKS = ("Reach", "Push", "PickAndPlace")
NEEDS = 'MuJoCo and gymnasium-robotics are the [mujoco] extra: pip install "dagger-gym[mujoco]".'


def clone_microseconds(env_id: str, repeats: int = 2000) -> float:
    """CPU microseconds of one ``get_state`` plus ``set_state`` on the unwrapped env."""
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    start = time.process_time()
    for _ in range(repeats):
        env.set_state(env.get_state())
    return (time.process_time() - start) / repeats * 1e6


def expert_success(env_id: str, episodes: int) -> list[float]:
    """``task_metrics["success"]`` of the expert's episodes on seeds 0 .. episodes - 1."""
    env = gym.make(env_id)
    successes = []
    for seed in range(episodes):
        env.reset(seed=seed)
        while True:
            *_, terminated, truncated, info = env.step(env.unwrapped.expert_action())
            if terminated or truncated:
                successes.append(info["task_metrics"]["success"])
                break
    return successes


def wilson(successes: float, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95% Wilson score interval of a success rate."""
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def save_frame(path: str) -> None:
    """Save a frame of the pick-and-place expert carrying the block (seed 0, step 25)."""
    from PIL import Image

    env = gym.make("DaggerGym/FetchPickAndPlace-v0", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(25):
        env.step(env.unwrapped.expert_action())
    Image.fromarray(env.render()).save(path)
    print(f"\nsaved {path}")


def main() -> None:
    """Print the tables."""
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog=NEEDS,
        formatter_class=argparse.RawDescriptionHelpFormatter,  # the pip line unbroken
    )
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--frame", default=None, help="save a PNG of PickAndPlace here")
    args = parser.parse_args()
    try:
        require_extra("mujoco", "this benchmark")
    except MissingExtraError as error:
        parser.exit(2, f"{parser.prog}: error: {error}\n")
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    registration.register()
    actions = list(np.random.default_rng(0).uniform(-1, 1, (1000, 4)).astype(np.float32))
    cartpole = best_rate(
        with_actions(gym.make("CartPole-v1").unwrapped, [0, 1], args.steps * 20), args.repeats
    )
    print(f"{'env':<52} {'steps/s':>9} {'/CartPole':>10} {'/original':>10}")
    print(f"{'CartPole-v1 (raw)':<52} {cartpole:>9,.0f} {1.0:>10.4f}")
    for task in TASKS:
        original = best_rate(
            with_actions(gym.make(f"Fetch{task}-v4"), actions, args.steps), args.repeats
        )
        env_id = f"DaggerGym/Fetch{task}-v0"
        rows = [
            (f"Fetch{task}-v4 (gymnasium-robotics), random", original),
            (
                f"{env_id}, random",
                best_rate(with_actions(gym.make(env_id), actions, args.steps), args.repeats),
            ),
            (
                f"{env_id}, QueryExpert labels",
                best_rate(
                    with_query_expert(QueryExpert(gym.make(env_id), "env"), args.steps),
                    args.repeats,
                ),
            ),
        ]
        for name, rate in rows:
            print(f"{name:<52} {rate:>9,.0f} {rate / cartpole:>10.4f} {rate / original:>10.3f}")
    print(f"\n{'task':<32} {'clone us':>9} {'expert success':>15} {'95% interval':>16}")
    for task in TASKS:
        env_id = f"DaggerGym/Fetch{task}-v0"
        successes = expert_success(env_id, args.episodes)
        low, high = wilson(sum(successes), len(successes))
        print(
            f"{env_id:<32} {clone_microseconds(env_id):>9.1f} "
            f"{sum(successes):>6.0f} / {len(successes):<6} [{low:.3f}, {high:.3f}]"
        )
    if args.frame:
        save_frame(args.frame)


if __name__ == "__main__":
    main()
