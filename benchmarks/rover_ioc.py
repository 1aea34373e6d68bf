"""IOC with unknown dynamics on the rover (reference §5.3, Algorithm 5.4): cost against rounds.

``DaggerGym/Rover-v0``: 10 training sites and 10 new sites (disjoint map seeds), the same
physics and cost on all of them, neither known to the learners. For each seed and each number
of demonstrations (``--demonstrations``, run i on training site ``i % 10``):

- **DAggerIOC** (Algorithm 5.4): maximum-entropy IOC in the learned model (Dirichlet counts per
  terrain and action, from the demonstrations' transitions first), then each round the policy
  runs ``--per-round`` transitions on the training sites, the model learns from them, and IOC
  is solved again.
- **BatchIOC**: the model of the demonstrations' transitions only.
- **OracleIOC**: the true model (the line of known dynamics).
- **BC** (``dagger_gym.trainers.BC``, an SB3 MLP on the observation, the local overhead view)
  on as many expert steps as the demonstrations hold; **DAgger** (``dagger_gym.trainers.DAgger``)
  querying the expert for every step of the same rounds (more of the expert than IOC needs).

The IOC methods' true cost is computed exactly (policy evaluation in the true model, from each
site's start); the imitation policies are run for ``--episodes`` seeded episodes per site, and
the expert on the same seeds. Printed: the cost relative to the expert's on the training and
on the new sites, mean and 95% interval over ``--seeds``, per round for the IOC methods and at
the end for the imitation ones; the recovered weights divided by the packed-soil weight, against
the true ones. Writes the figure (``--output``).

    python benchmarks/rover_ioc.py [--seeds 5] [--rounds 6] [--per-round 400]
        [--demonstrations 10 100] [--episodes 5] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # one core per worker: set before numpy loads

import numpy as np  # noqa: E402
from seeds import interval  # noqa: E402  (benchmarks/ is on the path)

from dagger_gym.envs.rover import TRUE_WEIGHTS, RoverEnv  # noqa: E402
from dagger_gym.envs.rover.maps import ROCKS, TERRAINS  # noqa: E402
from dagger_gym.trainers import BC, BatchIOC, DAgger, DAggerIOC, OracleIOC  # noqa: E402

IOC = {"DAggerIOC": DAggerIOC, "BatchIOC": BatchIOC, "OracleIOC": OracleIOC}
IMITATION = {"BC": BC, "DAgger": DAgger}
STYLES = {
    "DAggerIOC": ("tab:red", "-"),
    "BatchIOC": ("tab:blue", "--"),
    "OracleIOC": ("black", ":"),
    "BC": ("tab:green", "-."),
    "DAgger": ("tab:purple", "-."),
}


def sampled_ratio(act: Any, split: str, episodes: int) -> float:
    """Mean cost of ``act(env, obs)`` over seeded episodes of every site, over the expert's."""
    env = RoverEnv(split=split)
    totals = {"policy": 0.0, "expert": 0.0}
    for index in range(env.n_maps):
        for episode in range(episodes):
            for who in totals:
                obs, _ = env.reset(seed=1000 * index + episode, options={"map": index})
                done = False
                while not done:
                    action = env.expert_action() if who == "expert" else act(env, obs)
                    obs, _, terminated, truncated, info = env.step(action)
                    totals[who] += info["cost"]
                    done = terminated or truncated
    return totals["policy"] / totals["expert"]


def run(job: tuple[str, int, int, dict[str, Any]]) -> dict[str, Any]:
    """One method, one number of demonstrations, one seed."""
    method, demonstrations, seed, settings = job
    start = time.perf_counter()
    out: dict[str, Any] = {"method": method, "demonstrations": demonstrations, "seed": seed}
    if method in IOC:
        trainer = IOC[method]("maxent", "DaggerGym/Rover-v0", n_demonstrations=demonstrations,
                              transitions_per_round=settings["per_round"], seed=seed)  # fmt: skip
        trainer.learn(settings["per_round"] * settings["rounds"])
        history = trainer.round_history
        out["train"] = [row["eval_train_cost_ratio"] for row in history]
        out["test"] = [row["eval_test_cost_ratio"] for row in history]
        out["online_loss"] = [row["online_loss"] for row in history]
        out["feature_error"] = [row["feature_error"] for row in history]
        out["weights"] = trainer.weights / trainer.weights[0]
    else:
        import torch

        torch.set_num_threads(1)
        steps = demonstrations * RoverEnv().horizon
        per_round = steps if method == "BC" else settings["per_round"]
        budget = steps if method == "BC" else steps + settings["per_round"] * settings["rounds"]
        trainer = IMITATION[method]("MlpPolicy", "DaggerGym/Rover-v0", steps_per_round=per_round,
                                    n_eval_episodes=0, seed=seed)  # fmt: skip
        trainer.learn(budget)

        def act(env: Any, obs: np.ndarray) -> int:
            return int(trainer.predict(obs, deterministic=True)[0])

        out["train"] = [sampled_ratio(act, "train", settings["episodes"])]
        out["test"] = [sampled_ratio(act, "test", settings["episodes"])]
    out["seconds"] = time.perf_counter() - start
    return out


def report(outcomes: list[dict[str, Any]], demonstrations: int) -> None:
    """The tables of one number of demonstrations."""
    mine = [o for o in outcomes if o["demonstrations"] == demonstrations]
    print(f"\n## {demonstrations} demonstrations: true cost / the expert's, mean +- 95% interval")
    for split in ("train", "test"):
        print(f"  {'training' if split == 'train' else 'new'} sites:")
        for method in [*IOC, *IMITATION]:
            runs = [o for o in mine if o["method"] == method]
            if not runs:
                continue
            mean, half = interval(np.array([o[split] for o in runs]))
            cells = ", ".join(f"{m:.3f} +- {h:.3f}" for m, h in zip(mean, half, strict=True))
            label = "per round" if len(mean) > 1 else "at the end"
            print(f"    {method:<10} ({label}): {cells}")
    print("  weights / the packed-soil weight (true: "
          + ", ".join(f"{v / TRUE_WEIGHTS[0]:.2f}" for v in TRUE_WEIGHTS) + ")")  # fmt: skip
    names = [*TERRAINS, *(f"{rock} rock" for rock in ROCKS)]
    for method in IOC:
        runs = [o for o in mine if o["method"] == method]
        mean, half = interval(np.array([o["weights"] for o in runs]))
        cells = ", ".join(
            f"{n} {m:.2f}+-{h:.2f}" for n, m, h in zip(names, mean, half, strict=True)
        )
        print(f"    {method:<10}: {cells}")
    for method in ("DAggerIOC", "BatchIOC"):
        runs = [o for o in mine if o["method"] == method]
        loss, _ = interval(np.array([o["online_loss"] for o in runs]))
        print(f"    {method} online loss per round: " + ", ".join(f"{v:.3f}" for v in loss))


def plot(outcomes: list[dict[str, Any]], counts: list[int], output: Path) -> None:
    """Cost / the expert's against rounds: a row per number of demonstrations, train and new."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(len(counts), 2, figsize=(11, 3.4 * len(counts)), squeeze=False)
    for row, demonstrations in zip(axes, counts, strict=True):
        for axis, split in zip(row, ("train", "test"), strict=True):
            for method, (colour, line) in STYLES.items():
                runs = [o for o in outcomes if o["method"] == method
                        and o["demonstrations"] == demonstrations]  # fmt: skip
                mean, half = interval(np.array([o[split] for o in runs]))
                if len(mean) == 1:
                    axis.axhline(mean[0], color=colour, linestyle=line, label=method)
                    continue
                x = np.arange(1, len(mean) + 1)
                axis.plot(x, mean, line, color=colour, marker="o", markersize=3, label=method)
                axis.fill_between(x, mean - half, mean + half, color=colour, alpha=0.12)
            axis.axhline(1.0, color="grey", linewidth=1)
            axis.axhspan(0.95, 1.05, color="black", alpha=0.05)
            where = "training sites" if split == "train" else "new sites"
            axis.set_title(f"{demonstrations} demonstrations, {where}")
            axis.set_xlabel("round")
            axis.set_ylabel("true cost / expert's")
            axis.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    figure.tight_layout()
    output.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(output, dpi=100)


def main() -> None:
    """Run every (method, demonstrations, seed); print; write the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--per-round", type=int, default=400)
    parser.add_argument("--demonstrations", type=int, nargs="+", default=[10, 100])
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--output", type=Path, default=Path("docs/rover_ioc.png"))
    args = parser.parse_args()
    settings = {"per_round": args.per_round, "rounds": args.rounds, "episodes": args.episodes}
    print("settings:", settings, "seeds:", args.seeds, "demonstrations:", args.demonstrations)
    start = time.perf_counter()
    jobs = [
        (method, n, seed, settings)
        for n in args.demonstrations
        for method in [*IOC, *IMITATION]
        for seed in range(args.seeds)
    ]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        outcomes = list(pool.map(run, jobs))
    for n in args.demonstrations:
        report(outcomes, n)
    seconds: dict[str, float] = {}
    for outcome in outcomes:
        seconds[outcome["method"]] = seconds.get(outcome["method"], 0.0) + outcome["seconds"]
    print("\nseconds per method:", {k: round(v) for k, v in seconds.items()})
    plot(outcomes, args.demonstrations, args.output)
    print(f"wrote {args.output}; wall time {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
