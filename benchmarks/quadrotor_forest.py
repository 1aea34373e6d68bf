"""DAgger against supervised learning on ``DaggerGym/QuadrotorForest-v0`` (reference §5.5.1).

The experiment of Ross et al. (ICRA 2013; reference §5.5.1, issue 10): a drone flying at
constant forward speed through a forest learns to steer (its lateral velocity) from on-board
sensing only, its rangefinders, its velocity and attitude, by imitating a pilot; here the pilot
is the env's privileged lattice planner, which sees the map. After every round the learner
itself (not the mixture with the expert) flies the same held-out test forests,
``reset(seed=10_000 + k)`` for k < ``--test-forests``, for every method, seed and round, and is
scored by the reference's two figures:

- distance per collision: the total forward distance flown over the test forests divided by
  max(total collisions, 1) (metres between failures; a run without any collision scores its
  total distance);
- success rate: the fraction of test forests crossed to the goal line without a collision.

The methods (:class:`~dagger_gym.trainers.DAgger` and :class:`~dagger_gym.trainers.BC`, an
``MlpPolicy``, ``torch.set_num_threads(1)``), with equal expert labels per round:

| method | what a round does |
| --- | --- |
| Supervised | the expert flies ``--labels-per-round`` steps, all labelled; refit on all of D |
| DAgger | beta_i = I(i = 1) (``"indicator"``, the reference's parameter-free variant): the |
|  | expert flies round 1, the learner every later round; every visited state labelled |

Settings (tuned on other forests, ``--test-seed 20000``, then run once on the test forests;
the same for both methods): ``--rounds`` 10 rounds of ``--labels-per-round`` 2,000 expert
labels (about two forests each, 20,000 in all), the lateral speed as ``--discrete-lateral``
21 classes (the env's ``discrete_lateral``: the policy is a classifier), a [256, 256] tanh MLP
(``MlpPolicy``, ``net_arch``), warm-started Follow-the-Leader with 2,000 gradient steps of 64
samples a round (``learner_kwargs``), learning rate 1e-3, no evaluation inside the trainer
(``n_eval_episodes=0``, so the last round's policy is scored: the test forests never select
a policy), ``--test-forests`` 100. Each (method, seed) run is seeded and runs in its own
process (a ``spawn`` pool of ``--workers``), so the workers change only the wall time: about
14 minutes on 2 cores, almost all of it flying the 100 test forests after every round.

Why classes (diagnosed on 200 tuning forests at round 10, continuous steering): DAgger's
collisions were head-on hits of trees inside the corridor that its rangefinders had shown for
about 5 s (never less than 2.4 s), so the information was there. With a tree under 1.5 m
ahead the expert's labels in D are bimodal (55% at most -0.6, 45% at least +0.6, none between:
swerve left or right), and a regression averages them: in the last second before a collision
the learner's command was under 0.3 in size in 49-60% of the steps, the expert's in 0-2%.
More gradient steps (6,000) fit D better (R^2 0.90 against 0.85) and left that unchanged. With
21 classes the policy picks a side: over 4 seeds DAgger's tree collisions fell from 70 to 11
and its success rose from 0.905 to 0.964 (supervised, 2 seeds: 0.73 to 0.825), and its
distance per collision went from 2.9x to 4.9x supervised's. What the classes add: corridor
exits on 2 of the 4 seeds (9 each), the corridor's edge being shown only by the observation's
lateral offset. Tuned before that, with continuous steering: [64, 64] against [256, 256], and
the observation's lateral offset (without it most failures of both methods were corridor
exits); 30 test forests gave 2.0x, so the evaluation was widened to 100 forests (decided on
the tuning forests), which then gave 1.6x on the test forests at round 10 (DAgger 0.92 +-0.05
success, 477 m per collision; supervised 0.77 +-0.17, 306 m): the result that led to the
diagnosis above.

Measured on the test forests (``python benchmarks/quadrotor_forest.py``, 840 s on 2 cores),
round 10: DAgger 0.93 +-0.10 success (the expert 1.00) and 1,557 +-3,033 m per collision,
supervised 0.83 +-0.12 and 350 +-279 m: 4.4x. The ratio of the seed means, rounds 1 to 10:
1.0 3.1 2.7 6.2 4.3 4.7 3.2 2.6 6.2 4.4, at least 2.6x from round 2 on. DAgger's success passes
90% of the expert's from round 5 on (0.90, 0.91 at round 8, 0.93 at 10), and it flies several
times farther per collision than supervised learning at equal labels.

Distance per collision is a ratio with a heavy tail (a seed without a collision scores the
whole 3,000 m of the 100 forests, and a good policy's few collisions make one more or less
move it by a large fraction), and a policy's success moves by a few forests between rounds:
read the curves over several rounds, not one point.

Prints per round the mean over ``--seeds`` (3) and the half-width of a 95% Student-t
interval, DAgger's distance per collision over supervised's each round, the expert on the
same forests, and writes a PNG with both figures against the expert labels collected.

    python benchmarks/quadrotor_forest.py [--seeds 3] [--rounds 10] [--labels-per-round 2000]
        [--discrete-lateral 21] [--test-forests 100] [--workers 2]
        [--output docs/quadrotor_forest.png]
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from seeds import interval  # benchmarks/ is on the path

ENV_ID = "DaggerGym/QuadrotorForest-v0"
TEST_SEED = 10_000
"""Test forest k is ``reset(seed=TEST_SEED + k)``, for every method, seed and round."""
TUNING_SEED = 20_000
"""``--test-seed`` for tuning: other forests than the reported ones."""
METHODS = ("Supervised", "DAgger")
STYLES = {"Supervised": "tab:blue", "DAgger": "tab:red"}


def forest_scores(distances: np.ndarray, collisions: np.ndarray, successes: np.ndarray) -> tuple:
    """(distance per collision, success rate) of a set of test flights."""
    per_collision = float(distances.sum() / max(collisions.sum(), 1.0))
    return per_collision, float(successes.mean())


def run_method(name: str, seed: int, args: dict[str, Any]) -> dict[str, Any]:
    """One seeded run: expert labels, distance per collision and success after each round."""
    import gymnasium as gym
    import torch

    from dagger_gym.envs.quadrotor import registration
    from dagger_gym.trainers import BC, DAgger
    from dagger_gym.trainers.loop.evaluation import RoundEvaluator

    torch.set_num_threads(1)
    registration.register()
    tic = time.perf_counter()
    common = {
        "steps_per_round": args["labels_per_round"],
        "n_eval_episodes": 0,
        "learning_rate": args["learning_rate"],
        "learner_kwargs": {"gradient_steps": args["gradient_steps"], "batch_size": 64},
        "policy_kwargs": {"net_arch": list(args["net_arch"])},
        "seed": seed,
    }
    env_kwargs = env_arguments(args["discrete_lateral"])
    env = gym.make(ENV_ID, **env_kwargs)
    if name == "DAgger":
        model: Any = DAgger("MlpPolicy", env, beta_schedule="indicator", **common)
    else:
        model = BC("MlpPolicy", env, **common)
    tester = RoundEvaluator(ENV_ID, env_kwargs, args["test_forests"], None, args["test_seed"])
    labels, per_collision, success = [], [], []
    for round_index in range(args["rounds"]):
        model.learn(args["labels_per_round"], reset_num_timesteps=round_index == 0)
        flights = tester.run_episodes(model.policy, model.env)
        scores = forest_scores(
            *(np.array([v for v, _ in flights.metrics[key]]) for key in _METRICS)
        )
        labels.append(len(model.dataset))
        per_collision.append(scores[0])
        success.append(scores[1])
    return {
        "labels": np.array(labels, dtype=float),
        "per_collision": np.array(per_collision),
        "success": np.array(success),
        "seconds": time.perf_counter() - tic,
    }


_METRICS = ("distance", "collisions", "success")


def env_arguments(discrete_lateral: int) -> dict[str, Any]:
    """The forest's arguments: ``discrete_lateral`` classes of lateral speed, 0 for continuous."""
    return {"discrete_lateral": discrete_lateral} if discrete_lateral else {}


def expert_scores(
    test_forests: int, test_seed: int, env_kwargs: dict[str, Any]
) -> tuple[float, float]:
    """The expert (the planner) on the test forests, with the learners' action space."""
    import gymnasium as gym

    from dagger_gym.envs.quadrotor import registration

    registration.register()
    env = gym.make(ENV_ID, **env_kwargs)
    rows = []
    for k in range(test_forests):
        env.reset(seed=test_seed + k)
        while True:
            *_, terminated, truncated, info = env.step(env.unwrapped.expert_action())
            if terminated or truncated:
                rows.append([info["task_metrics"][key] for key in _METRICS])
                break
    return forest_scores(*np.array(rows).T)


def plot(results: dict[str, dict[str, np.ndarray]], expert: tuple, output: Path) -> None:
    """Distance per collision and success rate against expert labels, mean and 95% interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4.3))
    panels = (
        (left, "per_collision", "distance per collision (m)", expert[0]),
        (right, "success", "success rate (test forests)", expert[1]),
    )
    for axes, key, label, expert_value in panels:
        for name, result in results.items():
            mean, half = interval(result[key])
            x = result["labels"].mean(0)
            colour = STYLES[name]
            axes.plot(x, mean, color=colour, marker="o", markersize=3, label=name)
            axes.fill_between(
                x, np.maximum(mean - half, 0.0), mean + half, color=colour, alpha=0.15, lw=0
            )
        axes.axhline(expert_value, color="black", linestyle="--", linewidth=1, label="Expert")
        axes.set_xlabel("expert labels collected")
        axes.set_ylabel(label)
        axes.set_ylim(bottom=0.0)
        axes.grid(alpha=0.3)
        axes.legend(fontsize=8)
    right.set_ylim(0.0, 1.05)
    figure.suptitle(f"{ENV_ID}: DAgger vs supervised from on-board sensing (cf. reference §5.5.1)")
    figure.tight_layout()
    output.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(output, dpi=110)
    plt.close(figure)


def print_table(results: dict[str, dict[str, np.ndarray]], rounds: int) -> None:
    """Both figures at a few rounds (mean +- 95% half-width), and the seconds per run."""
    shown = sorted({r for r in (1, 2, 3, 5, 8, 10, 15, 20) if r <= rounds} | {rounds})
    for key, title, fmt in (
        ("per_collision", "distance per collision (m)", "{:>8.0f} +-{:<5.0f}"),
        ("success", "success rate", "{:>8.2f} +-{:<5.2f}"),
    ):
        print(f"\n{title} after each round (mean +-95% t-interval over the seeds)")
        print(f"{'method':<12}" + "".join(f"{'round ' + str(r):>16}" for r in shown))
        for name, result in results.items():
            mean, half = interval(result[key])
            print(f"{name:<12}" + "".join(fmt.format(mean[r - 1], half[r - 1]) for r in shown))
    first = next(iter(results.values()))["labels"].mean(0)
    print(f"{'labels':<12}" + "".join(f"{first[r - 1]:>16.0f}" for r in shown))
    if {"DAgger", "Supervised"} <= results.keys():
        dagger, supervised = (results[n]["per_collision"].mean(0) for n in ("DAgger", "Supervised"))
        ratio = dagger / supervised
        print(
            "DAgger / Supervised distance per collision (means over the seeds), rounds 1 to "
            f"{rounds}: " + " ".join(f"{r:.1f}" for r in ratio)
        )
    for name, result in results.items():
        print(f"{name}: {np.mean(result['seconds']):.0f} s per run")


def main() -> None:
    """Run every method on every seed, print the table, write the PNG."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--labels-per-round", type=int, default=2000)
    parser.add_argument("--gradient-steps", type=int, default=2000)
    parser.add_argument("--learning-rate", type=float, default=1e-3)
    parser.add_argument("--net-arch", type=int, nargs="+", default=[256, 256])
    parser.add_argument("--discrete-lateral", type=int, default=21, help="0: continuous")
    parser.add_argument("--test-forests", type=int, default=100)
    parser.add_argument("--test-seed", type=int, default=TEST_SEED)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--methods", nargs="*", default=list(METHODS), choices=list(METHODS))
    parser.add_argument("--output", default="docs/quadrotor_forest.png")
    args = parser.parse_args()
    tic = time.perf_counter()
    settings = vars(args)
    seeds = list(range(args.seeds))
    jobs = [(name, seed) for name in args.methods for seed in seeds]
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=context) as pool:
        futures = {job: pool.submit(run_method, *job, settings) for job in jobs}
        runs = {}
        for (name, seed), future in futures.items():
            run = runs[name, seed] = future.result()
            print(
                f"{name:<11} seed {seed}: {run['per_collision'][0]:.0f} m per collision, "
                f"success {run['success'][0]:.2f} (round 1) -> {run['per_collision'][-1]:.0f} m, "
                f"{run['success'][-1]:.2f} (round {args.rounds}), {run['seconds']:.0f} s",
                flush=True,
            )
    expert = expert_scores(args.test_forests, args.test_seed, env_arguments(args.discrete_lateral))
    results = {
        name: {
            key: np.stack([runs[name, seed][key] for seed in seeds])
            for key in ("labels", "per_collision", "success", "seconds")
        }
        for name in args.methods
    }
    print_table(results, args.rounds)
    print(
        f"expert on the same {args.test_forests} test forests: {expert[0]:.0f} m per collision, "
        f"success {expert[1]:.2f}"
    )
    plot(results, expert, Path(args.output))
    print(f"wrote {args.output}; {time.perf_counter() - tic:.0f} s wall, {args.workers} workers")


if __name__ == "__main__":
    main()
