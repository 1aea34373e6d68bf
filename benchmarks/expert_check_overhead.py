"""What checking every expert label costs, against a CartPole-v1 step.

Every label an expert returns is checked against the action space (shape, dtype, range,
finiteness: ``dagger_gym.experts.checks``). This prints steps per second of a raw
``gymnasium.make("CartPole-v1")``, of the same env in ``QueryExpert`` with the shipped expert,
with the check and with the check replaced by a bare ``np.asarray``, and the check's own cost
per call and per label (timed alone, for batches of 1 and 64, Discrete and Box), as a share
of a raw step (one label is due per env step).
Times are CPU time of this process (``time.process_time``), each the best of ``--repeats``
runs, so that other load on a shared machine counts as little as possible.

    python benchmarks/expert_check_overhead.py [--steps 5000] [--repeats 15]
"""

from __future__ import annotations

import argparse
import time
import timeit
from typing import Any

import gymnasium as gym
import numpy as np

from dagger_gym.experts import CallableExpert, Expert, expert_for
from dagger_gym.wrappers import QueryExpert


def seconds_per_step(env: gym.Env[Any, Any], steps: int) -> float:
    env.reset(seed=0)
    start = time.process_time()
    for step in range(steps):
        _, _, terminated, truncated, _ = env.step(step % 2)
        if terminated or truncated:
            env.reset()
    return (time.process_time() - start) / steps


def unchecked(expert: Expert) -> Expert:
    """The expert with its label check replaced by a bare ``np.asarray`` (on this instance).

    ``_label_check`` is what ``Expert.label`` calls at every query; replacing it is the only
    way to measure the same code path without the check.
    """
    expert._label_check = lambda actions, n_rows: np.asarray(actions)  # type: ignore[assignment]
    return expert


def check_seconds(expert: Expert, labels: np.ndarray, number: int) -> float:
    """One ``check_labels`` call (the public entry, one call more than QueryExpert's path)."""
    namespace = {"check": expert.check_labels, "labels": labels, "n_rows": len(labels)}
    timer = timeit.Timer("check(labels, n_rows)", timer=time.process_time, globals=namespace)
    return timer.timeit(number) / number


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5_000)
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()

    envs = {
        "raw gymnasium CartPole-v1": gym.make("CartPole-v1"),
        "QueryExpert(CartPole), checked": QueryExpert(
            gym.make("CartPole-v1"), expert_for("CartPole-v1")
        ),
        "QueryExpert(CartPole), unchecked": QueryExpert(
            gym.make("CartPole-v1"), unchecked(expert_for("CartPole-v1"))
        ),
    }
    best = dict.fromkeys(envs, np.inf)
    for _ in range(args.repeats):  # interleaved, so that a burst of load hits all alike
        for name, env in envs.items():
            best[name] = min(best[name], seconds_per_step(env, args.steps))
    raw = best["raw gymnasium CartPole-v1"]

    print(f"{'env':40s} {'steps/s':>10s} {'us/step':>8s} {'vs raw':>7s}")
    for name, seconds in best.items():
        print(f"{name:40s} {1 / seconds:10.0f} {seconds * 1e6:8.2f} {seconds / raw:7.2f}")
    overhead = best["QueryExpert(CartPole), checked"] - best["QueryExpert(CartPole), unchecked"]
    print(
        f"checked - unchecked QueryExpert step: {overhead * 1e9:.0f} ns "
        f"= {100 * overhead / raw:.1f}% of a raw step"
    )

    box_expert = CallableExpert(lambda obs: obs, gym.spaces.Box(-2.0, 2.0, (1,), np.float32))
    cases = {
        "Discrete(2), batch 1": (expert_for("CartPole-v1"), np.array([1])),
        "Discrete(2), batch 64": (expert_for("CartPole-v1"), np.arange(64) % 2),
        "Box(1,), batch 1": (box_expert, np.zeros((1, 1), np.float32)),
        "Box(1,), batch 64": (box_expert, np.zeros((64, 1), np.float32)),
    }
    print()
    print(f"{'check_labels alone':40s} {'ns/call':>10s} {'ns/label':>9s} {'% of raw step':>14s}")
    number = 10_000
    for name, (expert, labels) in cases.items():
        seconds = min(check_seconds(expert, labels, number) for _ in range(args.repeats))
        per_label = seconds / len(labels)
        print(
            f"{name:40s} {seconds * 1e9:10.0f} {per_label * 1e9:9.0f} "
            f"{100 * per_label / raw:13.1f}%"
        )


if __name__ == "__main__":
    main()
