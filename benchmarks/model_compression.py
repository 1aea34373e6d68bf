"""Model compression by DAgger (reference §5.4) against iLQR, counting simulator evaluations.

The system is a known simulator: the helicopter's funnel flown faster than Figure 19's (one
revolution in ``--revolution-time`` seconds instead of 15, up to 6.3 m/s at 10 s), without and
with a constant wind; and the quadrotor's waypoint course as a control task
(``DaggerGym/QuadrotorTracking-v0``: MuJoCo, 450 steps, rounds of ``--quadrotor-per-round``).
Both methods start from the same controls, the task's first target control held (a trim that
does not follow the path), and both are scored on the same ``--test-episodes`` seeded episodes
of the task after each of their steps:

- **DAgger-compression** (``DAggerModelCompression``): each round runs the newest controller on
  the simulator (noise and all, N(0, 0.1^2) added to its controls; round 1 the held control),
  refits a time-varying linear model (ridge per step, smoothing window 5) to every transition
  so far, and solves TVLQR in it. Simulator evaluations: the transitions collected.
- **iLQR** (:func:`dagger_gym.control.ilqr`) on the noise-free simulator with the task's
  quadratic cost, its dynamics' Jacobians by central differences (2 (n + m) evaluations per
  step per iteration: 32 for the helicopter, 44 for the quadrotor's 18-entry state) and its
  line-search rollouts; the controller is its trajectory with
  its local feedback. Simulator evaluations: every one-step call, counted. Checkpoints after
  1, 2, 4, ... iterations (each warm-started from the last), up to ``--ilqr-iterations``.
- **L**: the env's expert, TVLQR on the true linearisation along the target (a line).

Printed per panel: the test cost relative to L at each checkpoint with the evaluations spent
(DAgger-compression: mean and 95% interval over ``--seeds``; iLQR is deterministic), the
evaluations each needed to come within 10% of L, and where one does not converge, its last
numbers. Writes the figure (``--output``).

    python benchmarks/model_compression.py [--seeds 3] [--rounds 16] [--per-round 1500]
        [--revolution-time 10] [--wind 3] [--ilqr-iterations 64] [--no-quadrotor]
        [--quadrotor-per-round 4500] [--quadrotor-rounds 20] [--workers 2]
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

from dagger_gym.control import QuadraticCost, ilqr  # noqa: E402
from dagger_gym.envs.helicopter import HelicopterEnv  # noqa: E402
from dagger_gym.envs.helicopter.model import transition  # noqa: E402
from dagger_gym.sysid import AffineController, evaluate_controller  # noqa: E402
from dagger_gym.trainers.sysid import DAggerModelCompression  # noqa: E402

TEST_SEED = 54_000


QUADROTOR = "quadrotor course"


def panels(args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    """The env's arguments per panel (the quadrotor's: its tracking task's defaults)."""
    fast = {"task": "funnel", "revolution_time": args.revolution_time}
    tasks: dict[str, dict[str, Any]] = {
        f"funnel, {args.revolution_time:g} s": {**fast, "wind": (0.0, 0.0)},
        f"funnel, {args.revolution_time:g} s, wind {args.wind:g} m/s": {
            **fast,
            "wind": (args.wind, 0.0),
        },
    }
    if args.quadrotor:
        tasks[QUADROTOR] = {}
    return tasks


def make_env(kwargs: dict[str, Any]) -> Any:
    """The helicopter for a funnel panel, the quadrotor's tracking task for its panel."""
    if not kwargs:
        from dagger_gym.envs.quadrotor.tracking import QuadrotorTrackingEnv

        return QuadrotorTrackingEnv()
    return HelicopterEnv(**kwargs)


def test_cost(controller: Any, kwargs: dict[str, Any], episodes: int) -> float:
    """Mean total cost of ``controller(obs, t)`` on the fixed test episodes of the task.

    ``controller="expert"``: the env's expert (the line L).
    """
    env = make_env(kwargs)

    def act(env: Any, obs: np.ndarray, t: int) -> np.ndarray:
        if controller == "expert":
            return np.asarray(env.unwrapped.expert_action(), dtype=np.float64)
        return np.asarray(controller(obs, t))

    return evaluate_controller(env, act, episodes, TEST_SEED, env.horizon)["mean_cost"]


def run_compression(job: tuple[str, dict[str, Any], int, dict[str, Any]]) -> dict[str, Any]:
    """One seed of DAgger-compression: the test cost of every round's controller."""
    panel, kwargs, seed, settings = job
    per_round, rounds = settings["per_round"], settings["rounds"]
    if not kwargs:
        per_round, rounds = settings["quadrotor_per_round"], settings["quadrotor_rounds"]
    trainer = DAggerModelCompression(
        "TimeVaryingLinearModel",
        make_env(kwargs),
        transitions_per_round=per_round,
        n_eval_episodes=0,  # tested below on the shared episodes
        model_kwargs={"smoothing": 5, "regularization": 1e-3},
        seed=seed,
    )
    start = time.perf_counter()
    trainer.learn(per_round * rounds)
    costs = [test_cost(c, kwargs, settings["test_episodes"]) for c in trainer.policies]
    evaluations = [per_round * (i + 1) for i in range(len(costs))]
    seconds = time.perf_counter() - start
    return {"panel": panel, "method": "compression", "seed": seed, "costs": costs,
            "evaluations": evaluations, "seconds": seconds}  # fmt: skip


def run_ilqr(job: tuple[str, dict[str, Any], int, dict[str, Any]]) -> dict[str, Any]:
    """The iLQR baseline from the held control: the test cost and evaluations at each checkpoint."""
    panel, kwargs, _, settings = job
    env = make_env(kwargs)
    calls = [0]
    if kwargs:
        task = env.task

        def step(x: np.ndarray, u: np.ndarray, t: int) -> np.ndarray:
            frame = np.broadcast_to(task.frames[t], (len(x), 2))
            next_frame = np.broadcast_to(task.frames[t + 1], (len(x), 2))
            return transition(x, u, frame, next_frame, 0, task.wind)
    else:
        task = env

        def step(x: np.ndarray, u: np.ndarray, t: int) -> np.ndarray:
            return env.step_model(x, u)

    def dynamics(x: np.ndarray, u: np.ndarray, t: int) -> np.ndarray:
        calls[0] += len(x)
        return step(x, u, t)

    Q, R = env.cost_matrices()
    cost = QuadraticCost(Q, R, Qf=Q, x_ref=task.x_ref, u_ref=task.u_ref)
    u = np.tile(task.u_ref[0], (task.horizon, 1))
    start = time.perf_counter()
    costs, evaluations, done, checkpoint = [], [], 0, 1
    iterations = settings["ilqr_iterations"] if kwargs else settings["quadrotor_ilqr_iterations"]
    while done < iterations:
        _, u, K, k = ilqr(
            dynamics,
            cost,
            task.x_ref[0],
            u,
            terminal_cost=cost.terminal,
            cost_derivatives=cost.derivatives,
            terminal_derivatives=cost.terminal_derivatives,
            vectorized=True,
            max_iterations=checkpoint - done,
        )
        done = checkpoint
        controller = AffineController(K, k, -np.ones(4), np.ones(4))
        costs.append(test_cost(controller, kwargs, settings["test_episodes"]))
        evaluations.append(calls[0])
        checkpoint *= 2
    return {"panel": panel, "method": "iLQR", "seed": 0, "costs": costs,
            "evaluations": evaluations, "seconds": time.perf_counter() - start}  # fmt: skip


def run(job: tuple[str, dict[str, Any], int, dict[str, Any], str]) -> dict[str, Any]:
    """Dispatch a job to its method."""
    *rest, method = job
    return (run_ilqr if method == "iLQR" else run_compression)(tuple(rest))  # type: ignore[arg-type]


def first_within(costs: np.ndarray, evaluations: list[int], expert: float) -> str:
    """The evaluations at the first checkpoint within 10% of L, or "not reached"."""
    hits = np.flatnonzero(np.asarray(costs) <= 1.1 * expert)
    return f"{evaluations[hits[0]]:,}" if len(hits) else "not reached"


def report(name: str, outcomes: list[dict[str, Any]], expert: float) -> None:
    """Cost / L at each checkpoint, and the evaluations to come within 10% of L."""
    print(f"\n## {name} (expert L = {expert:.3f}): test cost / L against simulator evaluations")
    ours = [o for o in outcomes if o["panel"] == name and o["method"] == "compression"]
    costs = np.array([o["costs"] for o in ours]) / expert
    mean, half = interval(costs)
    evaluations = ours[0]["evaluations"]
    cells = ", ".join(
        f"{e:,}: {m:.3g} +- {h:.2g}" for e, m, h in zip(evaluations, mean, half, strict=True)
    )
    print(f"DAgger-compression ({len(ours)} seeds): {cells}")
    reached = [first_within(o["costs"], evaluations, expert) for o in ours]
    print(f"  within 10% of L after (per seed): {', '.join(reached)}")
    (baseline,) = [o for o in outcomes if o["panel"] == name and o["method"] == "iLQR"]
    ratios = np.array(baseline["costs"]) / expert
    checkpoints = [2**i for i in range(len(ratios))]
    cells = ", ".join(
        f"{it} it / {e:,}: {r:.3g}"
        for it, e, r in zip(checkpoints, baseline["evaluations"], ratios, strict=True)
    )
    print(f"iLQR (deterministic): {cells}")
    print(
        "  within 10% of L after: "
        f"{first_within(baseline['costs'], baseline['evaluations'], expert)}"
    )


def plot(outcomes: list[dict[str, Any]], experts: dict[str, float], output: Path) -> None:
    """Cost / L (log) against simulator evaluations (log), one panel per task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    figure, axes = plt.subplots(1, len(experts), figsize=(5.5 * len(experts), 4), squeeze=False)
    for axis, (name, expert) in zip(axes[0], experts.items(), strict=True):
        ours = [o for o in outcomes if o["panel"] == name and o["method"] == "compression"]
        mean, half = interval(np.array([o["costs"] for o in ours]) / expert)
        x = np.array(ours[0]["evaluations"])
        axis.plot(x, mean, "o-", color="tab:red", markersize=3, label="DAgger-compression")
        axis.fill_between(x, np.maximum(mean - half, 0.5), mean + half, color="tab:red", alpha=0.15)
        (baseline,) = [o for o in outcomes if o["panel"] == name and o["method"] == "iLQR"]
        axis.plot(
            baseline["evaluations"],
            np.array(baseline["costs"]) / expert,
            "s--",
            color="tab:blue",
            markersize=3,
            label="iLQR",
        )
        axis.axhline(1.0, color="black", linewidth=1.5, label="L")
        axis.axhspan(0.5, 1.1, color="black", alpha=0.05)
        axis.set_xscale("log")
        axis.xaxis.set_minor_formatter(NullFormatter())  # the decades only: no crowded labels
        axis.set_yscale("log")
        axis.set_ylim(bottom=0.5)
        axis.set_xlabel("simulator evaluations (one-step calls)")
        axis.set_ylabel("test cost / L")
        axis.set_title(name)
        axis.grid(alpha=0.3, which="both")
    axes[0, 0].legend(fontsize=9)
    figure.tight_layout()
    output.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(output, dpi=100)


def main() -> None:
    """Run both methods on both panels; print the tables; write the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=16)
    parser.add_argument("--per-round", type=int, default=1500)
    parser.add_argument("--test-episodes", type=int, default=10)
    parser.add_argument("--revolution-time", type=float, default=10.0)
    parser.add_argument("--wind", type=float, default=3.0)
    parser.add_argument("--ilqr-iterations", type=int, default=64)
    parser.add_argument(
        "--quadrotor",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="the quadrotor's course panel (the [mujoco] extra)",
    )
    parser.add_argument("--quadrotor-per-round", type=int, default=4500)
    parser.add_argument("--quadrotor-rounds", type=int, default=20)
    parser.add_argument("--quadrotor-ilqr-iterations", type=int, default=8)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--output", type=Path, default=Path("docs/model_compression.png"))
    args = parser.parse_args()
    settings = {
        "per_round": args.per_round,
        "rounds": args.rounds,
        "test_episodes": args.test_episodes,
        "ilqr_iterations": args.ilqr_iterations,
        "quadrotor_per_round": args.quadrotor_per_round,
        "quadrotor_rounds": args.quadrotor_rounds,
        "quadrotor_ilqr_iterations": args.quadrotor_ilqr_iterations,
    }
    print("settings:", settings, "seeds:", args.seeds)
    start = time.perf_counter()
    tasks = panels(args)
    jobs = [(name, kwargs, 0, settings, "iLQR") for name, kwargs in tasks.items()]
    jobs += [
        (name, kwargs, seed, settings, "compression")
        for name, kwargs in tasks.items()
        for seed in range(args.seeds)
    ]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        outcomes = list(pool.map(run, jobs))
    experts = {
        name: test_cost("expert", kwargs, args.test_episodes) for name, kwargs in tasks.items()
    }
    for name in tasks:
        report(name, outcomes, experts[name])
    seconds: dict[str, float] = {}
    for outcome in outcomes:
        seconds[outcome["method"]] = seconds.get(outcome["method"], 0.0) + outcome["seconds"]
    print("\nseconds per method (all panels and seeds):", {k: round(v) for k, v in seconds.items()})
    plot(outcomes, experts, args.output)
    print(f"wrote {args.output}; wall time {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
