"""Steps per second of ``DaggerGym/Platformer-v0``, its planner's cost per label, its level.

Rows, all in one process (single-threaded), each the best of ``--repeats`` runs:

- Gymnasium's ``CartPole-v1``, raw ``step`` with alternating actions (the yardstick: these
  machines are noisy, so the ratio is the figure);
- the platformer with random actions, the observation included (target >= 5,000 steps/s);
- the same with the expert's label at every step (``expert_action()`` then ``step``): with a
  random driver, the planner searches at states it never planned for;
- the planner's milliseconds per label when it drives itself and when a random policy drives
  (target <= 5 ms on average);
- if pymunk is installed, its step and its ``space.copy()`` on a small scene (why the physics
  are tile physics: a clone is the planner's unit of work).

Then the expert's level: stages finished out of ``--stages`` at ``--difficulty`` and the mean
distance (units; a stage is 4,000).

    python benchmarks/platformer_speed.py [--steps 20000] [--stages 50] [--difficulty 1]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

from dagger_gym.envs.platformer import registration

registration.register()
ENV_ID = "DaggerGym/Platformer-v0"


def _best(run: Callable[[], float], repeats: int) -> float:
    return max(run() for _ in range(repeats))


def cartpole_steps_per_second(steps: int) -> float:
    """Raw steps/s of CartPole-v1 (unwrapped), resetting at episode ends."""
    env = gym.make("CartPole-v1").unwrapped
    env.reset(seed=0)
    start = time.perf_counter()
    for i in range(steps):
        _, _, terminated, _, _ = env.step(i & 1)
        if terminated:
            env.reset()
    return steps / (time.perf_counter() - start)


def platformer_steps_per_second(steps: int, label: bool, difficulty: int) -> float:
    """Steps/s of the platformer with random actions, optionally labelling every step."""
    env = gym.make(ENV_ID, difficulty=difficulty).unwrapped
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 2, size=(steps, 4)).astype(np.int8)
    start = time.perf_counter()
    for action in actions:
        if label:
            env.expert_action()
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def label_milliseconds(steps: int, driver: str, difficulty: int) -> float:
    """Mean ms per ``expert_action()`` with the expert or a random policy driving."""
    env = gym.make(ENV_ID, difficulty=difficulty).unwrapped
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    spent = 0.0
    for _ in range(steps):
        start = time.perf_counter()
        label = env.expert_action()
        spent += time.perf_counter() - start
        action = label if driver == "expert" else rng.integers(0, 2, size=4).astype(np.int8)
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return 1e3 * spent / steps


def pymunk_microseconds() -> tuple[float, float] | None:
    """(step, space.copy) in us: a player, 6 enemies, 40 static segments; None without pymunk."""
    try:
        import pymunk
    except ImportError:
        return None
    space = pymunk.Space()
    space.gravity = (0, -900)
    for i in range(40):
        space.add(pymunk.Segment(space.static_body, (i * 100, 0), (i * 100 + 90, 0), 1))
    for x in (10, 200, 350, 500, 650, 800, 950):
        body = pymunk.Body(1, float("inf"))
        body.position = (x, 20)
        space.add(body, pymunk.Poly.create_box(body, (14, 14)))
    start = time.perf_counter()
    for _ in range(2000):
        space.step(1 / 60)
    step = (time.perf_counter() - start) / 2000
    start = time.perf_counter()
    for _ in range(50):
        space.copy()
    return 1e6 * step, 1e6 * (time.perf_counter() - start) / 50


def expert_level(stages: int, difficulty: int) -> tuple[int, float, float]:
    """Stages finished by the planner, mean distance and ms per label, over stage seeds 0.."""
    env = gym.make(ENV_ID, difficulty=difficulty).unwrapped
    finished, distances, labels = 0, [], 0
    start = time.perf_counter()
    for stage_seed in range(stages):
        env.reset(seed=0, options={"stage_seed": stage_seed})
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(env.expert_action())
            labels += 1
            done = terminated or truncated
        finished += int(info["finished"])
        distances.append(info["distance"])
    spent = time.perf_counter() - start
    return finished, float(np.mean(distances)), 1e3 * spent / labels


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--stages", type=int, default=50)
    parser.add_argument("--difficulty", type=int, default=1)
    args = parser.parse_args()
    steps, repeats, difficulty = args.steps, args.repeats, args.difficulty
    cartpole = _best(lambda: cartpole_steps_per_second(5 * steps), repeats)
    rows = [
        ("CartPole-v1, raw step", cartpole),
        (
            "Platformer-v0, random actions",
            _best(lambda: platformer_steps_per_second(steps, False, difficulty), repeats),
        ),
        (
            "Platformer-v0, random actions + expert label",
            _best(lambda: platformer_steps_per_second(steps // 10, True, difficulty), repeats),
        ),
    ]
    print(f"{'env':<48} {'steps/s':>10} {'vs CartPole':>12}")
    for name, rate in rows:
        print(f"{name:<48} {rate:>10,.0f} {rate / cartpole:>12.3f}")
    print()
    for driver in ("expert", "random"):
        ms = label_milliseconds(steps // 10, driver, difficulty)
        print(f"planner label, {driver} driving: {ms:.2f} ms per label (target <= 5)")
    timings = pymunk_microseconds()
    if timings is not None:
        print(f"pymunk (for comparison): step {timings[0]:.0f} us, space.copy {timings[1]:,.0f} us")
    finished, distance, ms = expert_level(args.stages, difficulty)
    print(
        f"\nexpert (beam search, depth 6, beam 4), difficulty {difficulty}: finished "
        f"{finished}/{args.stages} stages, mean distance {distance:,.0f} of 4,000 units, "
        f"{ms:.2f} ms per label"
    )


if __name__ == "__main__":
    main()
