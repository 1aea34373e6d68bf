"""The shipped experts' levels on the new tasks (issue 8): what a learner is measured against.

Prints the kart's falls per lap over 20 laps, the platformer's stages finished out of 50 and the
mean distance (difficulty 1), and highway's collisions per 100 episodes, each episode from its own
seed and driven by the env's own ``expert_action()``.

    python benchmarks/expert_levels.py [--kart-laps 20] [--stages 50] [--highway-episodes 100]
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

import gymnasium as gym
import numpy as np

import dagger_gym  # noqa: F401  (registers the ids)

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


def run_expert(env_id: str, episodes: int, **kwargs: Any) -> list[dict[str, float]]:
    """The ``task_metrics`` of ``episodes`` expert episodes, episode k from seed k."""
    env = gym.make(env_id, **kwargs)
    results = []
    for seed in range(episodes):
        env.reset(seed=seed)
        while True:
            _, _, terminated, truncated, info = env.step(env.unwrapped.expert_action())
            if terminated or truncated:
                results.append(dict(info["task_metrics"]))
                break
    env.close()
    return results


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kart-laps", type=int, default=20)
    parser.add_argument("--stages", type=int, default=50)
    parser.add_argument("--highway-episodes", type=int, default=100)
    args = parser.parse_args()
    rows = []
    tic = time.perf_counter()
    kart = run_expert("DaggerGym/Kart-v0", args.kart_laps)
    falls = sum(m["falls_per_lap"] * m.get("weight", 1.0) for m in kart)
    laps = sum(m.get("weight", 1.0) for m in kart)
    text = f"{falls / laps:.3f} falls per lap over {laps:.1f} laps"
    rows.append(("DaggerGym/Kart-v0", text, time.perf_counter() - tic))
    tic = time.perf_counter()
    stages = run_expert("DaggerGym/Platformer-v0", args.stages, difficulty=1)
    finished = int(sum(m["finished"] for m in stages))
    distance = float(np.mean([m["distance"] for m in stages]))
    text = f"{finished}/{len(stages)} stages finished, mean distance {distance:,.0f}"
    rows.append(("DaggerGym/Platformer-v0", text, time.perf_counter() - tic))
    tic = time.perf_counter()
    highway = run_expert("DaggerGym/Highway-v0", args.highway_episodes)
    collisions = float(sum(m["collisions"] for m in highway))
    speed = float(np.mean([m["mean_speed"] for m in highway]))
    text = (
        f"{100 * collisions / len(highway):.1f} collisions per 100 episodes "
        f"({len(highway)} run), mean speed {speed:.1f} m/s"
    )
    rows.append(("DaggerGym/Highway-v0", text, time.perf_counter() - tic))
    print(f"{'task':<26} {'expert level':<58} {'wall s':>7}")
    for env_id, text, seconds in rows:
        print(f"{env_id:<26} {text:<58} {seconds:>7.1f}")


if __name__ == "__main__":
    main()
