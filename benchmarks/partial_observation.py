"""Beyond full state: subspace identification from histories where the observation is not the state.

Reference §5.2 (Algorithm 5.3). Two hover panels whose observation is not Markov:

- **hover, delay 1, hidden**: the control is applied one step late and the pending one is not
  observed (``delay=1, observe_pending=False``).
- **hover, position-attitude**: ``observation="position_attitude"``, no velocities and no
  rates, with ``--sensor-noise`` (m, rad) on every entry: 0.5 mm and 0.5 mrad by default, a
  motion-capture system's accuracy; ``--sweep`` adds Dsub's final cost at other noise levels
  (3 seeds each), since the privileged expert's L does not depend on the sensors and a
  controller that estimates velocities from noisy positions pays for the noise.

Methods, all from the same exploration nu_en (the expert plus N(0, 0.1^2) controls, from the
task's start) and tested on the same ``--test-episodes`` seeded episodes of the real system
after every round (a round's controller, not the best so far):

- **Dsub**: ``DAggerSubspaceID`` (Algorithm 5.3), half nu and half the current controller; a
  linear information state of the last ``--past`` steps, chosen by the SVD of the
  past-future cross-covariance (``--future`` steps), and LQR in it.
- **Bsub**: ``BatchSubspaceID``, the same model from nu only.
- **Den**: ``DAggerSysID`` (Algorithm 4.4) on the same observations: a linear model of the
  observation as if it were the state.
- **L**: the env's expert, privileged (LQR on the true state); a line.

Printed per panel: the mean test cost and the half-width of a 95% Student-t interval over the
seeds against transitions, with the final ratio to L (the table of Figure 19); the latent
dimension each seed chose at the end, with its singular values' ratios (the smallest kept and
the first dropped, over the largest); and the online loss of the subspace trainers per round
(the one-step error of the observation on each round's new data before the update: whether
the joint update is no-regret the reference leaves open, so it is measured here). Writes the
figure in the style of Figure 19 (``--output``).

    python benchmarks/partial_observation.py [--seeds 5] [--rounds 16] [--per-round 1000]
        [--sensor-noise 0.0005] [--sweep 0 0.001 0.003 0.01] [--past 3] [--future 3]
        [--workers 2]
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
from figure19_helicopter import plot, print_table, shown_rounds  # noqa: E402
from seeds import interval  # noqa: E402  (benchmarks/ is on the path)

from dagger_gym.envs.helicopter import HelicopterEnv  # noqa: E402
from dagger_gym.sysid import evaluate_controller  # noqa: E402
from dagger_gym.trainers.sysid import (  # noqa: E402
    BatchSubspaceID,
    DAggerSubspaceID,
    DAggerSysID,
)

PANELS: dict[str, dict[str, Any]] = {
    "hover, delay 1, hidden": {"delay": 1, "observe_pending": False},
    "hover, position-attitude": {"observation": "position_attitude"},
}
METHODS: dict[str, type] = {
    "Dsub": DAggerSubspaceID,
    "Bsub": BatchSubspaceID,
    "Den": DAggerSysID,
}
STYLES = {"Dsub": ("tab:red", "-"), "Bsub": ("tab:blue", "--"), "Den": ("tab:brown", ":")}
TEST_SEED = 52_000


def env_kwargs(panel: str, settings: dict[str, Any]) -> dict[str, Any]:
    """The helicopter's arguments for a panel (hover; the sensor noise where sensors are)."""
    kwargs: dict[str, Any] = {"task": "hover", **PANELS[panel]}
    if kwargs.get("observation") == "position_attitude":
        kwargs["sensor_noise"] = settings["sensor_noise"]
    return kwargs


def test_cost(act: Any, kwargs: dict[str, Any], episodes: int) -> dict[str, float]:
    """Mean total cost (and failures) of ``act(env, obs, t)`` on the fixed test episodes."""
    env = HelicopterEnv(**kwargs)
    return evaluate_controller(env, act, episodes, TEST_SEED, env.horizon)


def run(job: tuple[str, str, int, dict[str, Any]]) -> dict[str, Any]:
    """Train one method on one panel with one seed; test every round's controller."""
    panel, method, seed, settings = job
    kwargs = env_kwargs(panel, settings)
    trainer_class = METHODS[method]
    subspace = trainer_class is not DAggerSysID
    model_kwargs = (
        {"past": settings["past"], "future": settings["future"]}
        if subspace
        else {"regularization": 1e-3}
    )
    trainer = trainer_class(
        "SubspaceModel" if subspace else "LinearModel",
        HelicopterEnv(**kwargs),
        exploration="en",
        exploration_kwargs={"noise_std": 0.1},
        transitions_per_round=settings["per_round"],
        n_eval_episodes=0,  # tested below on the shared fixed episodes
        model_kwargs=model_kwargs,
        seed=seed,
    )
    start = time.perf_counter()
    trainer.learn(settings["per_round"] * settings["rounds"])
    costs = [
        test_cost(lambda _, obs, t, c=c: c(obs, t), kwargs, settings["test_episodes"])["mean_cost"]
        for c in trainer.policies
    ]
    history = trainer.round_history
    return {
        "panel": panel,
        "method": method,
        "seed": seed,
        "costs": costs,
        "online_loss": [row.get("online_loss", np.nan) for row in history],
        "latent": {
            key: history[-1].get(key, np.nan)
            for key in ("latent_dim", "singular_value_ratio", "dropped_value_ratio")
        },
        "seconds": time.perf_counter() - start,
        "noise": settings["sensor_noise"],
    }


def main() -> None:
    """Run every (panel, method, seed); print the tables; write the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=16)
    parser.add_argument("--per-round", type=int, default=1000)
    parser.add_argument("--test-episodes", type=int, default=20)
    parser.add_argument("--sensor-noise", type=float, default=0.0005)
    parser.add_argument(
        "--sweep",
        type=float,
        nargs="*",
        default=[0.0, 0.001, 0.003, 0.01],
        help="other sensor noises for Dsub on the position-attitude panel (3 seeds each)",
    )
    parser.add_argument("--past", type=int, default=3)
    parser.add_argument("--future", type=int, default=3)
    parser.add_argument("--panels", nargs="*", default=list(PANELS), choices=list(PANELS))
    parser.add_argument("--methods", nargs="*", default=list(METHODS), choices=list(METHODS))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--output", type=Path, default=Path("docs/partial_observation.png"))
    args = parser.parse_args()
    settings = {
        "per_round": args.per_round,
        "rounds": args.rounds,
        "test_episodes": args.test_episodes,
        "sensor_noise": args.sensor_noise,
        "past": args.past,
        "future": args.future,
    }
    print("settings:", settings, "seeds:", args.seeds)
    start = time.perf_counter()
    jobs = [
        (panel, method, seed, settings)
        for panel in args.panels
        for method in args.methods
        for seed in range(args.seeds)
    ]
    sweep = "hover, position-attitude" in args.panels and "Dsub" in args.methods
    sweep_noises = [noise for noise in args.sweep if sweep and noise != args.sensor_noise]
    jobs += [
        ("hover, position-attitude", "Dsub", seed, {**settings, "sensor_noise": noise})
        for noise in sweep_noises
        for seed in range(min(3, args.seeds))
    ]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        every = list(pool.map(run, jobs))
    outcomes = every[: len(every) - len(sweep_noises) * min(3, args.seeds)]
    swept = every[len(outcomes) :]
    experts = {
        panel: test_cost(
            lambda env, obs, t: env.unwrapped.expert_action(),
            env_kwargs(panel, settings),
            args.test_episodes,
        )["mean_cost"]
        for panel in args.panels
    }
    results: dict[str, dict[str, np.ndarray]] = {}
    for panel in args.panels:
        results[panel] = {}
        for method in args.methods:
            runs = [o for o in outcomes if o["panel"] == panel and o["method"] == method]
            results[panel][method] = np.array([o["costs"] for o in runs])
        print_table(panel, results[panel], experts[panel], args.per_round)
        for method in args.methods:
            runs = [o for o in outcomes if o["panel"] == panel and o["method"] == method]
            if METHODS[method] is DAggerSysID:
                continue
            dims = ", ".join(
                f"seed {o['seed']}: {o['latent']['latent_dim']:.0f} "
                f"(kept {o['latent']['singular_value_ratio']:.3g}, "
                f"dropped {o['latent']['dropped_value_ratio']:.3g})"
                for o in runs
            )
            print(f"  {method} latent dimension at the end: {dims}")
            loss, _ = interval(np.array([o["online_loss"][1:] for o in runs]))
            shown = [r - 1 for r in shown_rounds(args.rounds) if r > 0]
            cells = ", ".join(f"round {r + 2}: {loss[r]:.4g}" for r in shown if r < len(loss))
            print(f"  {method} online loss (mean over seeds): {cells}")
    if sweep_noises:
        print("\n## hover, position-attitude: Dsub's final cost / L against the sensor noise")
        noises = sorted([args.sensor_noise, *sweep_noises])
        for noise in noises:
            kwargs = env_kwargs("hover, position-attitude", {"sensor_noise": noise})
            expert = test_cost(
                lambda env, obs, t: env.unwrapped.expert_action(), kwargs, args.test_episodes
            )["mean_cost"]
            if noise == args.sensor_noise:
                runs = [o for o in outcomes if o["panel"] == "hover, position-attitude"]
                runs = [o for o in runs if o["method"] == "Dsub"]
            else:
                runs = [o for o in swept if o["noise"] == noise]
            finals = np.array([o["costs"][-1] for o in runs]) / expert
            mean, half = interval(finals[:, None])
            print(
                f"  sensor noise {noise:g} m, rad: {mean[0]:.3g} +- {half[0]:.2g} "
                f"({len(runs)} seeds; L = {expert:.3f})"
            )
    seconds: dict[str, float] = {}
    for outcome in every:
        seconds[outcome["method"]] = seconds.get(outcome["method"], 0.0) + outcome["seconds"]
    print("\nseconds per method (all panels and seeds):", {k: round(v) for k, v in seconds.items()})
    plot(results, experts, args.per_round, args.output, STYLES)
    print(f"wrote {args.output}; wall time {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
