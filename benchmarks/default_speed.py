"""DAgger with the project's defaults against the ``imitation`` library, time and peak memory.

The protocol of issue 19 (and of ``imitation``'s DAgger on CartPole): 3 seeds x 10 rounds of
500 expert labels on CartPole-v1 with the shipped expert, 10 deterministic evaluation episodes
after each round, everything else at its default (``DAgger("MlpPolicy", "CartPole-v1",
steps_per_round=500, seed=s)``: warm-started Follow-the-Leader with its default schedule of
gradient steps, the optimizer SB3 builds, run by the learner with its fused Adam kernel).
Two evaluation set-ups: the default (one evaluation env per episode, stepped together) and one
evaluation env running the episodes one after another, as ``imitation``'s ``evaluate_policy``
on one env does (``n_eval_envs=1``).

Each run is a fresh subprocess, so that its peak RSS (``ru_maxrss``) is its own, and runs take
turns (``--repeats`` rounds of all of them; medians are printed), so that a noisy machine
slows them alike. What runs:

- this checkout (the one holding this script);
- ``--baseline PATH``: another checkout of the project (say today's main, cloned elsewhere),
  imported through ``PYTHONPATH`` (each run checks that ``dagger_gym`` and its trainers come
  from it);
- ``--imitation-python PATH``: a Python with ``imitation`` installed (its own venv: it pins
  Gymnasium 0.29 and SB3 2.2), running ``imitation_protocol.py``; skipped when absent. Made
  with ``python -m venv /tmp/imitvenv && /tmp/imitvenv/bin/pip install torch==2.13.0
  imitation==1.0.1`` (torch first and pinned, or pip brings a CUDA build);

Times are CPU seconds (and wall seconds) for all seeds, construction included, with
``--threads`` torch threads
(default 1, for every run: with torch's default of one thread per core, a 2-core machine shared
with other work was measured 10x slower on some steps). Ratios are against the runs of the same
invocation, and the targets are issue 19's (this checkout over imitation: 0.25 for the default
protocol, 0.45 for one evaluation env). Memory is peak RSS minus the floor of a subprocess that
only imports torch and SB3; also shown is the floor of one that trains an SB3 ``MlpPolicy`` for
one step (torch's optimizer imports ``torch._dynamo``, and with it sympy, on its first use,
whoever trains).

    python benchmarks/default_speed.py [--baseline /tmp/leanbase]
        [--imitation-python /tmp/imitvenv/bin/python] [--repeats 1]
        [--seeds 3] [--rounds 10] [--steps 500] [--eval-episodes 10] [--threads 1]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
CHECKOUT = HERE.parent
FLOORS = {
    "import": "import torch, stable_baselines3",
    "train": (
        "import torch, stable_baselines3, gymnasium as gym\n"
        "from stable_baselines3.common.policies import ActorCriticPolicy\n"
        "env = gym.make('CartPole-v1')\n"
        "policy = ActorCriticPolicy(env.observation_space, env.action_space, lambda _: 1e-3)\n"
        "obs = torch.zeros(8, 4)\n"
        "policy.predict(obs.numpy(), deterministic=True)\n"
        "loss = -policy.evaluate_actions(obs, torch.zeros(8))[1].mean()\n"
        "loss.backward(); policy.optimizer.step()\n"
    ),
}
"""What the memory floors run: the imports alone, and one training step of an SB3 policy."""
SPLIT = ("collect_time", "update_time", "eval_time")
"""The round history's time split (the rest of a seed's time is construction, logging...)."""
TARGETS = {"default": 0.25, "one-env": 0.45}
"""Issue 19's targets for this checkout's time over imitation's."""
REPORT = "import resource; print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"


def peak_mib() -> float:
    """This process's peak RSS in MiB (``ru_maxrss`` is in KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def worker(args: argparse.Namespace) -> None:
    """One tree's protocol in this process; prints one JSON line."""
    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    tic = time.perf_counter()
    import dagger_gym
    from dagger_gym.trainers import DAgger
    from dagger_gym.trainers.loop import evaluation

    tree = Path(args.worker).resolve()
    for module in (dagger_gym, evaluation):
        if not Path(module.__file__).resolve().is_relative_to(tree):
            raise RuntimeError(f"{module.__name__} comes from {module.__file__}, not from {tree}.")
    runs = []
    import_seconds = time.perf_counter() - tic
    for seed in range(args.seeds):
        tic, cpu = time.perf_counter(), time.process_time()
        model = DAgger(
            "MlpPolicy",
            "CartPole-v1",
            steps_per_round=args.steps,
            seed=seed,
            n_eval_episodes=args.eval_episodes,
            n_eval_envs=args.n_eval_envs,
        )
        model.learn(args.rounds * args.steps)
        history = model.round_history
        split = {key: sum(row[key] for row in history) for key in SPLIT}
        runs.append(
            {
                "seconds": time.perf_counter() - tic,
                "cpu": time.process_time() - cpu,
                **split,
                "labels": int(history[-1]["expert_labels"]),
                "returns": [row["eval_mean_reward"] for row in history],
            }
        )
    print(json.dumps({"runs": runs, "import_seconds": import_seconds, "peak_mib": peak_mib()}))


def run_json(command: list[str], env: dict[str, str] | None = None) -> Any:
    """Run ``command``; its last stdout line, as JSON (stderr is dropped unless it fails)."""
    done = subprocess.run(command, capture_output=True, text=True, env=env, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def floor(python: str, kind: str) -> float:
    """Peak RSS (MiB) of a fresh ``python`` that runs ``FLOORS[kind]``."""
    return float(run_json([python, "-c", FLOORS[kind] + "\n" + REPORT])) / 1024


def tree_job(tree: Path, n_eval_envs: int | None, args: argparse.Namespace) -> list[str]:
    command = [sys.executable, str(Path(__file__).resolve()), "--worker", str(tree)]
    command += ["--seeds", str(args.seeds), "--rounds", str(args.rounds)]
    command += ["--steps", str(args.steps), "--eval-episodes", str(args.eval_episodes)]
    command += ["--threads", str(args.threads)]
    if n_eval_envs is not None:
        command += ["--n-eval-envs", str(n_eval_envs)]
    return command


def imitation_available(python: str | None) -> bool:
    if not python or not Path(python).exists():
        return False
    found = subprocess.run([python, "-c", "import imitation"], capture_output=True, check=False)
    return found.returncode == 0


def measure(args: argparse.Namespace) -> tuple[dict[str, list[dict[str, Any]]], dict[str, float]]:
    """Every run, ``--repeats`` times in turn; and the memory floors."""
    trees = {"now": CHECKOUT}
    if args.baseline:
        trees["base"] = Path(args.baseline).resolve()
    jobs: dict[str, tuple[list[str], dict[str, str] | None]] = {}
    if imitation_available(args.imitation_python):
        script = [args.imitation_python, str(HERE / "imitation_protocol.py")]
        script += ["--seeds", str(args.seeds), "--rounds", str(args.rounds)]
        script += ["--steps", str(args.steps), "--eval-episodes", str(args.eval_episodes)]
        jobs["imitation"] = ([*script, "--eval-envs", "1", "--threads", str(args.threads)], None)
    for name, tree in trees.items():
        path = os.pathsep.join(filter(None, [str(tree), os.environ.get("PYTHONPATH")]))
        env = {**os.environ, "PYTHONPATH": path}
        for protocol, n_eval_envs in (("default", None), ("one-env", 1)):
            jobs[f"{name} {protocol}"] = (tree_job(tree, n_eval_envs, args), env)
    results: dict[str, list[dict[str, Any]]] = {name: [] for name in jobs}
    for repeat in range(args.repeats):
        for name, (command, env) in jobs.items():
            tic = time.perf_counter()
            results[name].append(run_json(command, env))
            print(f"  repeat {repeat + 1}, {name}: {time.perf_counter() - tic:.0f} s", flush=True)
    floors = {kind: floor(sys.executable, kind) for kind in FLOORS}
    if "imitation" in jobs:
        floors["imitation import"] = floor(args.imitation_python, "import")
    return results, floors


def seconds(result: dict[str, Any], key: str = "seconds") -> float:
    return sum(run.get(key, 0.0) for run in result["runs"])


def median(results: list[dict[str, Any]], key: str = "seconds") -> float:
    return statistics.median(seconds(result, key) for result in results)


def report(
    results: dict[str, list[dict[str, Any]]], floors: dict[str, float], args: argparse.Namespace
) -> None:
    """Print the time table (ratios to the baseline and to imitation), the split, the memory."""
    print(
        f"\nDAgger, CartPole-v1: {args.seeds} seeds x {args.rounds} rounds of {args.steps} "
        f"labels, {args.eval_episodes} evaluation episodes a round; torch threads "
        f"{args.threads or 'default'}; medians of {args.repeats} repeats; seconds for all seeds"
    )
    imitation = median(results["imitation"], "cpu") if "imitation" in results else None
    if imitation is not None:
        labels = statistics.median(
            sum(run["labels"] for run in result["runs"]) for result in results["imitation"]
        )
        print(f"imitation: SimpleDAggerTrainer, one eval env, {labels:.0f} labels")
    print(
        f"{'protocol':<9} {'run':<10} {'CPU s':>7} {'/baseline':>9} {'/imitation':>10}  "
        f"{'wall s':>7} {'/imitation':>10}  target (CPU)"
    )
    rows = [("imitation", "imitation")] if imitation is not None else []
    for protocol in ("default", "one-env"):
        rows += [(protocol, run) for run in ("base", "now")]
    for protocol, run in rows:
        name = run if run == "imitation" else f"{run} {protocol}"
        if name not in results:
            continue
        cpu, wall = median(results[name], "cpu"), median(results[name])
        base = results.get(f"base {protocol}")
        cells = [f"{protocol:<9} {run:<10} {cpu:>7.1f}"]
        cells.append(f"{cpu / median(base, 'cpu'):>9.2f}" if base else f"{'-':>9}")
        cells.append(f"{cpu / imitation:>10.2f} " if imitation else f"{'-':>10} ")
        cells.append(f"{wall:>7.1f}")
        if imitation is not None:
            cells.append(f"{wall / median(results['imitation']):>10.2f} ")
        if imitation and run == "now":
            met = cpu / imitation <= TARGETS[protocol]
            cells.append(f"<= {TARGETS[protocol]}: {'met' if met else 'NOT met'}")
        print(" ".join(cells))
    print(
        f"\nper seed, wall s {'run':<18} {'collect':>8} {'update':>8} {'evaluate':>8} {'other':>8}"
    )
    for name in results:
        if name != "imitation":
            total = median(results[name]) / args.seeds
            parts = [median(results[name], key) / args.seeds for key in SPLIT]
            cells = "".join(f" {value:>8.2f}" for value in [*parts, total - sum(parts)])
            print(f"{'':<16} {name:<18}{cells}")
    print("\nmean evaluation return after each round (over seeds; first repeat)")
    for name, runs in results.items():
        returns = [run["returns"] for run in runs[0]["runs"]]
        means = [statistics.fmean(column) for column in zip(*returns, strict=True)]
        print(f"  {name:<18} " + " ".join(f"{value:>5.0f}" for value in means))
    training = floors["train"] - floors["import"]
    print(
        f"\npeak RSS, MiB (floors: torch + SB3 imported {floors['import']:.0f}; one training step "
        f"of an SB3 MlpPolicy {floors['train']:.0f}, {training:+.0f})"
    )
    for name, runs in results.items():
        own_floor = floors.get("imitation import", 0.0) if name == "imitation" else floors["import"]
        above = statistics.median(result["peak_mib"] for result in runs) - own_floor
        print(
            f"  {name:<18} {above + own_floor:>5.0f}: {above:>+4.0f} above the import floor, "
            f"{above - training:>+4.0f} above the training floor"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="another checkout of the project, to compare with")
    parser.add_argument("--imitation-python", default="/tmp/imitvenv/bin/python")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (0: its default)")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--n-eval-envs", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args)
        return
    results, floors = measure(args)
    report(results, floors, args)


if __name__ == "__main__":
    main()
