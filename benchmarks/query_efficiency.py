"""Expert labels and interventions needed to reach 90% of the expert: DAgger against the gates.

On three tasks, with 3 seeds, every method learns from the same expert and is evaluated after
each round by its learner alone on held-out episodes:

| task | score (higher is better; the expert's is 1) | held-out episodes |
| --- | --- | --- |
| kart (``DaggerGym/Kart-v0``) | 1 / (1 + falls per lap) | laps of another track |
| quadrotor forest | distance per collision / the expert's | other forests |
| Fetch PickAndPlace | success rate / the expert's (1.0) | other goals and objects |

The methods: DAgger (every visited state labelled), HG-DAgger (the learner drives, a simulated
human takes over where the discrepancy exceeds the gate, as the zoo's entry), SafeDAgger,
EnsembleDAgger, LazyDAgger and ThriftyDAgger (``interventions_per_round`` = ``--budget``).
Round 1 of every method is the same expert demonstration; a round is the same number of env
steps for all, and the methods that label only some states (HG-DAgger, Safe, Lazy, Thrifty) run
``--rounds-factor`` times as many rounds, since env steps are cheap and labels are what is
compared. For each (task, method, seed) the
script records the labels and interventions (context switches) the expert gave by the first
round whose score reaches ``--level`` (0.9) of the expert's, prints the mean over the seeds that
reached it (and how many did; reached means held for two consecutive rounds, since one
round's score is noisy), DAgger's labels over the best gated method's, ThriftyDAgger's
realised interventions per round against its budget, and the cost with a price per label and
per context switch (:class:`~dagger_gym.experts.CostedExpert`'s prices, ``--switch-cost``).
Writes the curves, score against labels and against interventions, to ``--output``.

    python benchmarks/query_efficiency.py [--tasks kart forest fetch] [--seeds 3] [--workers 2]
        [--rounds-factor 3] [--budget 15] [--save RESULTS.json] [--load A.json B.json ...]
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

METHODS = ("dagger", "hg-dagger", "safe-dagger", "ensemble-dagger", "lazy-dagger", "thrifty-dagger")
SPARSE = ("hg-dagger", "safe-dagger", "lazy-dagger", "thrifty-dagger")
"""The methods that label only some of the visited states (``--rounds-factor`` more rounds)."""


@dataclass
class Task:
    """One task's settings, the same for every method."""

    env_id: str
    policy: str
    steps_per_round: int
    rounds: int
    n_eval: int
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    eval_env_kwargs: dict[str, Any] = field(default_factory=dict)
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    learner_kwargs: dict[str, Any] = field(default_factory=dict)
    gate: float = 0.5
    hand_back: float = 0.1
    failure_key: str | None = None


TASKS = {
    "kart": Task(
        "DaggerGym/Kart-v0",
        "MlpPolicy",
        steps_per_round=250,
        rounds=8,
        n_eval=3,
        eval_env_kwargs={"track_seed": 7},
        policy_kwargs={"net_arch": [64, 64]},
        learner_kwargs={"gradient_steps": 500, "batch_size": 128},
        gate=0.25,
        hand_back=0.02,
        failure_key="fell",
    ),
    "forest": Task(
        "DaggerGym/QuadrotorForest-v0",
        "MlpPolicy",
        steps_per_round=500,
        rounds=8,
        n_eval=10,
        env_kwargs={"discrete_lateral": 21},
        policy_kwargs={"net_arch": [128, 128]},
        learner_kwargs={"gradient_steps": 500, "batch_size": 64},
        gate=0.5,
        hand_back=0.0,
        failure_key="collided",
    ),
    "fetch": Task(
        "DaggerGym/FetchPickAndPlace-v0",
        "MultiInputPolicy",
        steps_per_round=500,
        rounds=16,
        n_eval=20,
        policy_kwargs={"net_arch": [256, 256]},
        learner_kwargs={"gradient_steps": 500, "batch_size": 128},
        gate=0.25,
        hand_back=0.02,
    ),
}


def score(task: str, row: dict[str, float], n_eval: int, expert_distance: float) -> float:
    """The round's score against the expert's (1 = the expert's level)."""
    if task == "kart":
        return 1.0 / (1.0 + row["eval_falls_per_lap"])
    if task == "forest":
        total = row["eval_distance"] * n_eval
        per_collision = total / max(row["eval_collisions"] * n_eval, 1.0)
        return per_collision / (expert_distance * n_eval)
    return row["eval_success"]


def make_trainer(task_name: str, method: str, seed: int, args: argparse.Namespace) -> Any:
    """The trainer of one run."""
    from dagger_gym.trainers import ALGOS

    task = TASKS[task_name]
    kwargs: dict[str, Any] = {
        "steps_per_round": task.steps_per_round,
        "n_eval_episodes": task.n_eval,
        "eval_env_kwargs": {**task.env_kwargs, **task.eval_env_kwargs} or None,
        "policy_kwargs": task.policy_kwargs,
        "learner_kwargs": task.learner_kwargs,
        "return_best": False,
        "seed": seed,
    }
    if method == "hg-dagger":
        kwargs["gate"] = task.gate
    elif method == "ensemble-dagger":
        kwargs["gate"] = task.gate
    elif method != "dagger":
        kwargs["disagreement_threshold"] = task.gate
        kwargs["hand_back"] = None if method == "safe-dagger" else task.hand_back
    if method == "thrifty-dagger":
        kwargs["interventions_per_round"] = args.budget
        kwargs["failure_key"] = task.failure_key
    env: Any = task.env_id
    if task.env_kwargs:
        import gymnasium as gym

        env = gym.make(task.env_id, **task.env_kwargs)
    return ALGOS[method](task.policy, env, **kwargs)


def run(job: tuple[str, str, int, argparse.Namespace]) -> dict[str, Any]:
    """One (task, method, seed) run: its rounds' labels, interventions and scores."""
    import torch

    import dagger_gym  # noqa: F401  (registers the envs)

    torch.set_num_threads(1)
    task_name, method, seed, args = job
    args = argparse.Namespace(**{k: v for k, v in vars(args).items() if k != "load"})
    tic = time.perf_counter()
    model = make_trainer(task_name, method, seed, args)
    task = TASKS[task_name]
    rounds = task.rounds * (args.rounds_factor if method in SPARSE else 1)
    model.learn(rounds * task.steps_per_round)
    rows = []
    for row in model.round_history[:rounds]:
        rows.append(
            {
                "labels": row["labels_total"],
                "interventions": row["interventions_total"],
                "round_interventions": row["interventions"],
                "row": {k: v for k, v in row.items() if k.startswith("eval_")},
            }
        )
    return {
        "task": task_name,
        "method": method,
        "seed": seed,
        "rounds": rows,
        "seconds": time.perf_counter() - tic,
    }


def expert_distance() -> float:
    """The expert's distance on a forest: it crosses every one (``expert_levels.py``)."""
    import gymnasium as gym

    import dagger_gym  # noqa: F401

    env = gym.make(TASKS["forest"].env_id, **TASKS["forest"].env_kwargs)
    return float(env.unwrapped.forest_length)


def main() -> None:
    """Run the grid, print the tables, plot the curves."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="*", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--methods", nargs="*", default=list(METHODS), choices=list(METHODS))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--level", type=float, default=0.9)
    parser.add_argument("--budget", type=int, default=15, help="ThriftyDAgger's interventions")
    parser.add_argument("--switch-cost", type=float, default=10.0, help="labels per switch")
    parser.add_argument(
        "--rounds-factor",
        type=int,
        default=1,
        help="rounds of the methods that label only some states, per round of DAgger's",
    )
    parser.add_argument("--output", default="docs/query_efficiency.png")
    parser.add_argument("--save", help="write the runs' results to this JSON file")
    parser.add_argument("--load", nargs="*", help="report and plot saved results instead")
    args = parser.parse_args()
    if args.load:
        results = [r for path in args.load for r in json.loads(Path(path).read_text())]
        args.tasks = [t for t in TASKS if any(r["task"] == t for r in results)]
    else:
        jobs = [
            (t, m, s, args) for t in args.tasks for m in args.methods for s in range(args.seeds)
        ]
        tic = time.perf_counter()
        with ProcessPoolExecutor(args.workers) as pool:
            results = list(pool.map(run, jobs))
        print(f"{len(jobs)} runs in {time.perf_counter() - tic:.0f} s")
        if args.save:
            Path(args.save).write_text(json.dumps(results))
    distance = expert_distance() if "forest" in args.tasks else 1.0
    report(results, args, distance)
    plot(results, args, distance)


def _scores(result: dict[str, Any], distance: float) -> np.ndarray:
    task = TASKS[result["task"]]
    return np.array(
        [score(result["task"], r["row"], task.n_eval, distance) for r in result["rounds"]]
    )


def reached(result: dict[str, Any], level: float, distance: float) -> tuple[float, float] | None:
    """(labels, interventions) when the score has held the level for two rounds, or None.

    A single round's score is noisy (10 forests, 3 laps), so the level counts as reached at
    the second of two consecutive rounds at or above it: what the expert had given by then.
    """
    scores = _scores(result, distance)
    hits = np.flatnonzero((scores[:-1] >= level) & (scores[1:] >= level))
    if not len(hits):
        return None
    second = result["rounds"][int(hits[0]) + 1]
    return second["labels"], second["interventions"]


def report(results: list[dict[str, Any]], args: argparse.Namespace, distance: float) -> None:
    """The tables: labels and interventions to the level; the budget; the cost."""
    for task in args.tasks:
        print(f"\n## {task}: labels / interventions to {args.level:.0%} of the expert")
        print(
            "| method | seeds reaching | labels | interventions | cost | labels spent | "
            "last score | s |"
        )
        print("| --- | --- | --- | --- | --- | --- | --- | --- |")
        means: dict[str, float] = {}
        reaching: dict[str, str] = {}
        for method in args.methods:
            runs = [r for r in results if r["task"] == task and r["method"] == method]
            hits = [h for h in (reached(r, args.level, distance) for r in runs) if h]
            last = np.mean([_scores(r, distance)[-1] for r in runs])
            spent = np.mean([r["rounds"][-1]["labels"] for r in runs])
            seconds = np.mean([r["seconds"] for r in runs])
            reaching[method] = f"{len(hits)}/{len(runs)}"
            if hits:
                labels = float(np.mean([h[0] for h in hits]))
                switches = float(np.mean([h[1] for h in hits]))
                cost = labels + args.switch_cost * switches
                means[method] = labels
                print(
                    f"| {method} | {len(hits)}/{len(runs)} | {labels:,.0f} | {switches:,.0f} | "
                    f"{cost:,.0f} | {spent:,.0f} | {last:.3f} | {seconds:.0f} |"
                )
            else:
                print(
                    f"| {method} | 0/{len(runs)} | - | - | - | {spent:,.0f} | {last:.3f} | "
                    f"{seconds:.0f} |"
                )
        gated = {m: v for m, v in means.items() if m not in ("dagger", "hg-dagger")}
        if "dagger" not in means and gated and "dagger" in args.methods:
            best = min(gated, key=gated.get)  # type: ignore[arg-type]
            spent = max(
                r["rounds"][-1]["labels"]
                for r in results
                if r["task"] == task and r["method"] == "dagger"
            )
            print(
                f"DAgger did not reach the level in {spent:,.0f} labels; {best} reached it at "
                f"{gated[best]:,.0f} ({reaching[best]} seeds): a ratio of at least "
                f"{spent / gated[best]:.2f} (goal: at least 3)"
            )
        if "dagger" in means and gated:
            best = min(gated, key=gated.get)  # type: ignore[arg-type]
            print(
                f"DAgger's labels / {best}'s: {means['dagger'] / gated[best]:.2f} (goal: at "
                f"least 3; over the seeds that reached the level: DAgger {reaching['dagger']}, "
                f"{best} {reaching[best]})"
            )
        thrifty = [r for r in results if r["task"] == task and r["method"] == "thrifty-dagger"]
        if thrifty:
            per_round = [x["round_interventions"] for r in thrifty for x in r["rounds"][1:]]
            print(
                f"ThriftyDAgger's interventions per round (rounds 2+): mean "
                f"{np.mean(per_round):.2f} against a budget of {args.budget} "
                f"({np.mean(per_round) / args.budget:.0%}); min {min(per_round):.0f}"
            )


def plot(results: list[dict[str, Any]], args: argparse.Namespace, distance: float) -> None:
    """Score against labels (top) and against interventions (bottom), one column per task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, len(args.tasks), figsize=(5 * len(args.tasks), 8), squeeze=False)
    for column, task in enumerate(args.tasks):
        for method in args.methods:
            runs = [r for r in results if r["task"] == task and r["method"] == method]
            if not runs:
                continue
            length = min(len(r["rounds"]) for r in runs)
            scores = np.mean([_scores(r, distance)[:length] for r in runs], axis=0)
            labels = np.mean([[x["labels"] for x in r["rounds"][:length]] for r in runs], 0)
            switches = np.mean(
                [[x["interventions"] for x in r["rounds"][:length]] for r in runs], 0
            )
            axes[0, column].plot(labels, scores, marker="o", markersize=3, label=method)
            axes[1, column].plot(switches, scores, marker="o", markersize=3, label=method)
        for row, unit in enumerate(("expert labels", "interventions (context switches)")):
            axis = axes[row, column]
            axis.axhline(args.level, color="grey", linestyle=":", linewidth=1)
            axis.set_xscale("log")
            axis.set_xlabel(unit)
            axis.set_ylabel("score (expert = 1)")
            axis.set_title(f"{task}")
            axis.grid(alpha=0.3)
        axes[0, column].legend(fontsize=8)
    figure.tight_layout()
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
