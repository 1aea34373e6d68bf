"""How inference machines scale with the scene: a pass, and training, against the points.

For scenes of ``--sizes`` points (``DaggerGym/PointCloud-v0``'s generator, k = 8 neighbours):

- one inference pass of a BP-style and of a mean-field machine (linear classifier; the median of
  ``--repeats``), in seconds and as a ratio to Gymnasium's CartPole-v1 raw step rate measured in
  the same run (steps of CartPole one could take in the time of the pass);
- two DAgger iterations (Algorithm 4.2) keeping every input met (``rows_per_pass=None``), with
  exact Follow-the-Leader (full-batch L-BFGS, so its cost is linear in the rows), in seconds,
  and the run's peak memory above a process that has only imported the modules.

Each size runs in its own subprocess (its peak RSS is its own). Growth is linear when the
seconds per 1,000 points and the memory added per 1,000 more points stay flat down the table.

    python benchmarks/inference_scale.py [--sizes 25000 50000 100000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np


def peak_mib() -> float:
    """This process's peak RSS in MiB (``ru_maxrss`` is in KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def cartpole_rate(steps: int = 20_000) -> float:
    """Raw CartPole-v1 steps per second (random actions, resets included)."""
    env = gym.make("CartPole-v1")
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 2, size=steps)
    tic = time.perf_counter()
    for action in actions:
        *_, terminated, truncated, _ = env.step(int(action))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - tic)


def worker(points: int, repeats: int) -> None:
    """One size: prints a JSON line of timings and memory."""
    import torch

    from dagger_gym.envs.pointcloud.scenes import scene_graph
    from dagger_gym.learners import ConvexFTL
    from dagger_gym.structured import GraphSplits, InferenceMachine, input_size, make_classifier
    from dagger_gym.trainers import StructuredDAgger

    torch.set_num_threads(1)
    floor = peak_mib()
    tic = time.perf_counter()
    train = scene_graph("train", 0, points).graph
    val = scene_graph("val", 0, points).graph
    make_seconds = time.perf_counter() - tic
    width = input_size(train.features.shape[1], 5)
    out = {"points": points, "edges": train.n_edges, "make_seconds": make_seconds}
    for messages in ("bp", "mean_field"):
        machine = InferenceMachine(make_classifier("linear", width, 5), 5, messages=messages)
        machine.n_passes = 1
        times = []
        for _ in range(repeats):
            tic = time.perf_counter()
            machine.predict(train)
            times.append(time.perf_counter() - tic)
        out[f"pass_{messages}"] = statistics.median(times)
    machine = InferenceMachine(make_classifier("linear", width, 5), 5, messages="bp")
    tic = time.perf_counter()
    graphs = GraphSplits([train], [val])
    model = StructuredDAgger(machine, graphs, ConvexFTL(max_iter=20), rows_per_pass=None)
    model.learn(2)
    out["train_seconds"] = time.perf_counter() - tic
    out["rows"] = len(model.dataset)
    out["train_mib"] = peak_mib() - floor
    print(json.dumps(out))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[25_000, 50_000, 100_000])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.worker, args.repeats)
        return
    rate = cartpole_rate()
    rows = []
    for size in args.sizes:
        command = [sys.executable, __file__, "--worker", str(size), "--repeats", str(args.repeats)]
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise SystemExit(f"{size} points failed:\n{done.stderr[-2000:]}")
        rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
    print(f"CartPole-v1 raw step rate in this run: {rate:,.0f} steps/s")
    print(
        f"{'points':>8} {'edges':>9} {'BP pass s':>10} {'(CartPole':>10} {'MF pass s':>10} "
        f"{'train s':>8} {'rows':>9} {'MiB':>6} {'train s/1k':>11} {'+MiB/1k':>8}"
    )
    previous: dict | None = None
    for row in rows:
        k = row["points"] / 1000
        slope = "-"
        if previous is not None:  # the memory added per 1,000 more points: flat if linear
            more = (row["points"] - previous["points"]) / 1000
            slope = f"{(row['train_mib'] - previous['train_mib']) / more:.2f}"
        print(
            f"{row['points']:>8} {row['edges']:>9} {row['pass_bp']:>10.3f} "
            f"{row['pass_bp'] * rate:>9,.0f}) {row['pass_mean_field']:>10.3f} "
            f"{row['train_seconds']:>8.1f} {row['rows']:>9} {row['train_mib']:>6.0f} "
            f"{row['train_seconds'] / k:>11.3f} {slope:>8}"
        )
        previous = row
    print(
        "(CartPole: raw steps one could take in the time of one BP pass; +MiB/1k: the peak "
        "memory added per 1,000 more points, the fixed cost of torch's optimizer imports left out)"
    )


if __name__ == "__main__":
    main()
