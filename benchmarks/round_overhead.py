"""Fixed cost of one round of each round loop: rounds of 1 label or transition each.

With one step per round, a round's cost is the loop's machinery (collection set-up, the update
call and its accounting, logging, the round history, the best-round bookkeeping, a checkpoint
where asked) rather than the work on data. Rows, each a fresh trainer per repeat:

- DAgger on CartPole-v1 (``steps_per_round=1``, ``n_eval_episodes=0``), with the learner cut to
  one gradient step per round (``learner_kwargs={"gradient_steps": 1}``) so that the update does
  not hide the loop, without and with ``checkpoint_dir`` (a checkpoint every round); and once
  with the default learner (its 1,000 gradient steps per round) as the constructor is usually
  called;
- DAggerSysID on DaggerGym/HelicopterHover-v0 (``"LinearModel"``, ``transitions_per_round=1``,
  ``n_eval_episodes=0``), without and with ``checkpoint_dir``; its round includes the model
  update and the LQR solve;
- OptimisticSysID on DaggerGym/RiverSwim-v0 with ``replan=1`` (one step per round, a plan per
  round).

A run of N rounds is ``--chunks`` calls of ``learn(N / chunks)`` on the same trainer (rounds,
dataset and counts carry over between calls), each timed, so that a per-round cost that grows
with the round number shows as first chunk against last chunk; ``--chunks 1`` is one
``learn(N)``. Building the trainer is not timed. Before each run, raw CartPole-v1 steps per CPU
second are measured (``env.step(env.action_space.sample())`` with resets) and the run's round
is also given as "CartPole steps per round" (CPU seconds per round times that rate), the figure
to compare between runs on a shared machine. Each figure is the median over ``--repeats`` runs;
times are CPU time of this process (``time.process_time``) unless labelled wall.

Threads: ``torch.set_num_threads(1)``, and OpenBLAS/OpenMP/MKL get 1 thread unless their
environment variables are already set (with 2 threads, numpy's small solves in the SysID round
were measured about 10x slower on a shared 2-core machine). Only public constructor arguments
are used, so the script runs unchanged against other versions of the trainers.

    python benchmarks/round_overhead.py [--repeats 3] [--rounds 200] [--sysid-rounds 50]
        [--optimistic-rounds 200] [--default-learner-rounds 20] [--chunks 4]
        [--cartpole-steps 20000]
"""

from __future__ import annotations

import os

# Before numpy is imported:
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import torch

from dagger_gym.trainers import DAgger, DAggerSysID, OptimisticSysID


def cartpole_rate(env: gym.Env, steps: int) -> float:
    """Raw CartPole-v1 steps per CPU second with random actions (resetting at episode ends)."""
    env.reset()
    start = time.process_time()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return steps / max(time.process_time() - start, 1e-9)


def dagger(checkpoint_dir: str | None, learner_kwargs: dict[str, Any] | None) -> Any:
    return DAgger(
        "MlpPolicy",
        "CartPole-v1",
        steps_per_round=1,
        n_eval_episodes=0,
        learner_kwargs=learner_kwargs,
        checkpoint_dir=checkpoint_dir,
        seed=0,
    )


def dagger_sysid(checkpoint_dir: str | None) -> Any:
    return DAggerSysID(
        "LinearModel",
        "DaggerGym/HelicopterHover-v0",
        transitions_per_round=1,
        n_eval_episodes=0,
        checkpoint_dir=checkpoint_dir,
        seed=0,
    )


def optimistic(checkpoint_dir: str | None) -> Any:
    if checkpoint_dir is not None:
        raise ValueError("OptimisticSysID has no checkpoint_dir.")
    return OptimisticSysID("DaggerGym/RiverSwim-v0", replan=1, seed=0)


def one_run(build: Callable[[str | None], Any], rounds: int, chunks: int, checkpoint: bool) -> dict:
    """Seconds per round of one fresh trainer over ``rounds`` rounds (CPU, wall, per chunk)."""
    sizes = [rounds // chunks + (i < rounds % chunks) for i in range(chunks)]
    sizes = [size for size in sizes if size > 0]
    with tempfile.TemporaryDirectory(prefix="round_overhead_") as folder:
        model = build(os.path.join(folder, "checkpoints") if checkpoint else None)
        cpu, wall, ran = [], 0.0, []
        for size in sizes:
            before = len(model.round_history)
            tic, wall_tic = time.process_time(), time.perf_counter()
            model.learn(size)
            cpu.append(time.process_time() - tic)
            wall += time.perf_counter() - wall_tic
            ran.append(len(model.round_history) - before)
    return {
        "rounds": sum(ran),
        "cpu": sum(cpu) / sum(ran),
        "wall": wall / sum(ran),
        "first": cpu[0] / ran[0],
        "last": cpu[-1] / ran[-1],
        "chunk": ran[-1],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=200, help="DAgger rounds per run")
    parser.add_argument("--sysid-rounds", type=int, default=50)
    parser.add_argument("--optimistic-rounds", type=int, default=200)
    parser.add_argument("--default-learner-rounds", type=int, default=20)
    parser.add_argument("--chunks", type=int, default=4, help="learn() calls per run")
    parser.add_argument("--cartpole-steps", type=int, default=20_000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    one_step = {"gradient_steps": 1}
    cases: list[tuple[str, Callable[[str | None], Any], int, bool]] = [
        ("DAgger CartPole, 1 grad step", lambda d: dagger(d, one_step), args.rounds, False),
        ("DAgger CartPole, 1 grad step, ckpt", lambda d: dagger(d, one_step), args.rounds, True),
        (
            "DAgger CartPole, default learner",
            lambda d: dagger(d, None),
            args.default_learner_rounds,
            False,
        ),
        ("DAggerSysID hover", dagger_sysid, args.sysid_rounds, False),
        ("DAggerSysID hover, ckpt", dagger_sysid, args.sysid_rounds, True),
        ("OptimisticSysID RiverSwim", optimistic, args.optimistic_rounds, False),
    ]
    reference = gym.make("CartPole-v1")
    reference.reset(seed=0)
    reference.action_space.seed(0)
    cartpole_rate(reference, 1000)  # warm-up
    rows, rates = [], []
    for name, build, rounds, checkpoint in cases:
        runs = []
        for _ in range(args.repeats):
            rate = cartpole_rate(reference, args.cartpole_steps)
            rates.append(rate)
            runs.append({**one_run(build, rounds, args.chunks, checkpoint), "rate": rate})
        rows.append((name, runs))
    print(
        f"CartPole-v1 raw (random actions): median {statistics.median(rates):,.0f} steps/CPU s, "
        f"range {min(rates):,.0f}-{max(rates):,.0f} over {len(rates)} measurements of "
        f"{args.cartpole_steps:,} steps; torch {torch.__version__}, "
        f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}; "
        f"medians of {args.repeats} repeats, {args.chunks} learn() calls per run"
    )
    print(
        f"{'round loop':<36}  {'rounds':>6}  {'CPU ms/round':>12}  {'wall ms/round':>13}  "
        f"{'first chunk ms':>14}  {'last chunk ms':>13}  {'CartPole steps/round':>20}"
    )
    for name, runs in rows:
        med = {key: statistics.median(run[key] for run in runs) for key in runs[0]}
        steps = statistics.median(run["cpu"] * run["rate"] for run in runs)
        print(
            f"{name:<36}  {int(med['rounds']):>6}  {med['cpu'] * 1e3:>12.3f}  "
            f"{med['wall'] * 1e3:>13.3f}  {med['first'] * 1e3:>14.3f}  "
            f"{med['last'] * 1e3:>13.3f}  {steps:>20,.0f}"
        )


if __name__ == "__main__":
    main()
