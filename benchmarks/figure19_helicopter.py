"""The reference's Figure 19: system identification of the helicopter, cost against data.

Protocol (reference §4.3, Figure 19; Ross & Bagnell 2012): learn a linear model of the
helicopter (time-varying along the funnel) from transitions of the real system, solve the LQR
controller in it each round, and test that controller on fixed test episodes of the real
system. Three panels: hover without delay, hover with a control delay of 1 step, the nose-in
funnel without delay. Methods:

| label | trainer | data |
| --- | --- | --- |
| Dt, De, Den | ``DAggerSysID`` (Algorithm 4.4) | half nu_t / nu_e / nu_en, half the controller |
| Bt, Be, Ben | ``BatchSysID`` (Algorithm 4.3) | nu_t / nu_e / nu_en only |
| A | ``AbbeelSysID`` (Abbeel & Ng 2005) | nu_e first, then the newest controller only |
| L | the env's expert | LQR of the true model linearised about the target (a line) |

The delay panel's helicopter applies each control one step late; its observation carries the
pending control, as the issue's state does, so the state is Markov and the expert L (LQR of
the linearised model with the pending control in its state) sees it whole. A linear model of
that state still cannot fit the helicopter everywhere (its rotations are not linear), and a
controller that acts one step late is more sensitive to the model's errors, so the fit depends
on where the data lie, which is the point of the panel. The funnel's target moves far and
fast, so a linear model per step is fitted to the states it is given, nowhere else. A fourth
panel, ``--panels "hover, delay 1, hidden"``, hides the pending control (``observe_pending=
False``): the observation is not Markov, and there no method learns (below).

Every round's controller (not the best so far) is tested on the same ``--test-episodes``
episodes (one ``HelicopterBatch`` with a fixed seed: the same noise for every method, round and
training seed), the cost being the episode's total ``cost`` (a failure charges the steps left
at ~1749 each, hence the log scale). Each (panel, method, seed) run is independent and seeded,
so ``--workers`` processes change nothing but the wall time (each runs numpy single-threaded).
Prints per panel a table of the mean cost and the half-width of a 95% Student-t interval over
the seeds, per method and round, with the final ratio to the expert, and writes the PNG.

Settings (printed by the script; all stated here and tunable by flags):

- ``noise_scale`` 1.0 (the simulator's own noise), 1,000 transitions per round, 16 rounds
  (16,000 transitions per run), 5 seeds, 20 test episodes.
- nu_t: start states x ~ N(x_ref(t), 0.3^2) per observation entry at a uniform step t,
  segments of 5 steps of u ~ N(u_ref(t), 0.1^2); nu_en: the expert plus N(0, 0.1^2) controls.
- models: ``LinearModel`` (ridge 1e-3) for hover, ``TimeVaryingLinearModel`` (ridge 1e-3,
  smoothing window 5 steps) for the funnel.

Tuning, stated honestly: the only setting chosen for its effect is nu_t's state spread. At
0.1 nu_t's states are where the controllers fly, so Bt reaches L as well as Dt (funnel, 8
rounds, 2 seeds: Dt 0.99 L, Bt 1.02 L); at 0.3 the linear (per-step) fit to nu_t alone is
biased where the controller flies and Bt stays above L (funnel 1.37 L, hover 1.17 L) while Dt,
whose other half of the data is the controller's own, reaches it (1.09 L, 1.02 L); at 0.5
neither does within 16 rounds (funnel: Dt 1.75 L, Bt 3.9 L). Measured (16 rounds, 5 seeds):

- Hover: Dt, Den, Ben reach L (Den and Ben go below it); Bt 1.17 L; Be never learns (the
  expert's controls are a linear function of the state: no excitation identifies B); De and A
  recover only once their own controllers' data excite the system, De not on every seed.
- Hover with delay 1: De 1.03 L, Dt 1.09 L, Den 0.83 L and Ben 0.87 L reach L; Bt 1.49 L does
  not (its fit to nu_t's broad states is biased where the controller flies, and the delayed
  controller amplifies the bias: 1.17 L without the delay), Be never learns, A 2.43 L.
- Hover with delay 1, pending control hidden (not drawn by default): every method fails on
  every round and seed (about 1.5e5, failures). With the control applied one step late and
  not observed, i.i.d. controls (nu_t, nu_en's noise) carry no information on the next state,
  and under the expert or a controller the control is a function of the state, so the fitted
  B is not the system's; LQR in such a model flies the real system into the failure bounds,
  and DAgger's own-state data (whose controls are collinear with the states) cannot correct B.
  Tried and not helping: ridge 1e-3 to 1e3, noise_scale 0.3, nu_t noise held over the segment.
- Funnel: Dt 1.09 L, Den 0.88 L, Ben 0.91 L reach L; Bt 1.37 L does not, Be never learns, De
  1.78 L and A 2.09 L recover late.

    python benchmarks/figure19_helicopter.py [--seeds 5] [--rounds 8] [--per-round 1000]
        [--workers 2] [--panels ...] [--output docs/figure19_helicopter.png]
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

from dagger_gym.envs.helicopter import HelicopterBatch, HelicopterEnv  # noqa: E402
from dagger_gym.trainers.sysid import AbbeelSysID, BatchSysID, DAggerSysID  # noqa: E402

PANELS: dict[str, dict[str, Any]] = {
    "hover": {"task": "hover", "delay": 0, "model": "LinearModel", "model_kwargs": {}},
    "hover, delay 1": {"task": "hover", "delay": 1, "model": "LinearModel", "model_kwargs": {}},
    "funnel": {
        "task": "funnel",
        "delay": 0,
        "model": "TimeVaryingLinearModel",
        "model_kwargs": {"smoothing": 5},
    },
    # Not drawn by default: the delay with the pending control hidden (non-Markov observation).
    "hover, delay 1, hidden": {
        "task": "hover",
        "delay": 1,
        "observe_pending": False,
        "model": "LinearModel",
        "model_kwargs": {},
    },
}
DEFAULT_PANELS = ["hover", "hover, delay 1", "funnel"]
METHODS: dict[str, tuple[type, str]] = {
    "Dt": (DAggerSysID, "t"),
    "De": (DAggerSysID, "e"),
    "Den": (DAggerSysID, "en"),
    "Bt": (BatchSysID, "t"),
    "Be": (BatchSysID, "e"),
    "Ben": (BatchSysID, "en"),
    "A": (AbbeelSysID, "e"),
}
STYLES = {
    "Dt": ("tab:red", "-"),
    "De": ("tab:orange", "-"),
    "Den": ("tab:brown", "-"),
    "Bt": ("tab:blue", "--"),
    "Be": ("tab:cyan", "--"),
    "Ben": ("tab:purple", "--"),
    "A": ("tab:green", ":"),
}
TEST_SEED = 19_000


def env_kwargs(panel: dict[str, Any], noise_scale: float) -> dict[str, Any]:
    """The helicopter's arguments for a panel."""
    return {
        "task": panel["task"],
        "delay": panel["delay"],
        "observe_pending": panel.get("observe_pending", True),
        "noise_scale": noise_scale,
    }


def test_costs(act: Any, kwargs: dict[str, Any], episodes: int) -> float:
    """Mean total cost of ``act(batch, obs, t)`` on the fixed test episodes."""
    batch = HelicopterBatch(episodes, seed=TEST_SEED, **kwargs)
    obs = batch.reset(seed=TEST_SEED)
    for t in range(batch.horizon):
        obs, _, _, info = batch.step(act(batch, obs, t))
    return float(np.mean(info["episode_cost"]))


def run(job: tuple[str, str, int, dict[str, Any]]) -> tuple[str, str, int, list[float], float]:
    """Train one method on one panel with one seed; the test cost of every round's controller."""
    panel_name, method, seed, settings = job
    panel = PANELS[panel_name]
    kwargs = env_kwargs(panel, settings["noise_scale"])
    trainer_class, exploration = METHODS[method]
    exploration_kwargs = {"noise_std": settings["control_noise"]} if exploration != "e" else {}
    if exploration == "t":
        exploration_kwargs.update(
            state_std=settings["state_noise"], segment_length=settings["segment"]
        )
    trainer = trainer_class(
        panel["model"],
        HelicopterEnv(**kwargs),
        exploration=exploration,
        exploration_kwargs=exploration_kwargs,
        transitions_per_round=settings["per_round"],
        n_eval_episodes=0,  # tested below on the shared fixed episodes
        model_kwargs={"regularization": settings["regularization"], **panel["model_kwargs"]},
        seed=seed,
    )
    start = time.perf_counter()
    trainer.learn(settings["per_round"] * settings["rounds"])
    costs = [
        test_costs(lambda _, obs, t, c=controller: c(obs, t), kwargs, settings["test_episodes"])
        for controller in trainer.policies
    ]
    return panel_name, method, seed, costs, time.perf_counter() - start


def shown_rounds(rounds: int) -> list[int]:
    """Round indices printed: 1, 2, 4, 8, ... and the last."""
    shown = [r for r in range(rounds) if (r + 1) & r == 0]
    return shown if shown[-1] == rounds - 1 else [*shown, rounds - 1]


def print_table(name: str, results: dict[str, np.ndarray], expert: float, per_round: int) -> None:
    """Mean +- interval per method at rounds 1, 2, 4, ..., last, and the final ratio to L."""
    shown = shown_rounds(next(iter(results.values())).shape[1])
    print(f"\n## {name}: mean test cost +- 95% t-interval (expert L = {expert:.3f})")
    header = "".join(f"{(r + 1) * per_round:>20,}" for r in shown)
    print(f"{'method':<6}{header}{'final/L':>10}")
    for method, values in results.items():
        mean, half = interval(values)
        cells = "".join(f"{mean[r]:>10.3g} +- {half[r]:<7.2g}" for r in shown)
        print(f"{method:<6}{cells}{mean[-1] / expert:>10.3g}")


def plot(
    all_results: dict[str, dict[str, np.ndarray]],
    experts: dict[str, float],
    per_round: int,
    output: Path,
    styles: dict[str, tuple[str, str]] = STYLES,
) -> None:
    """The panels top to bottom as in the reference, each as two plots.

    Left, the cost on a log axis (failures cost ~1e5); right, the cost relative to L near 1,
    where the methods that fly differ. ``styles``: each method's colour and line.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = len(all_results)
    figure, axes = plt.subplots(rows, 2, figsize=(11, 3.2 * rows), squeeze=False)
    for (full, zoom), (name, results) in zip(axes, all_results.items(), strict=True):
        expert = experts[name]
        for method, values in results.items():
            mean, half = interval(values)
            x = per_round * np.arange(1, len(mean) + 1)
            color, line = styles[method]
            style = {"color": color, "marker": "o", "markersize": 3}
            full.plot(x, mean, line, label=method, **style)
            full.fill_between(
                x, np.maximum(mean - half, 0.5 * expert), mean + half, color=color, alpha=0.12
            )
            zoom.plot(x, mean / expert, line, **style)
            ratio, spread = mean / expert, half / expert
            zoom.fill_between(  # only where the method flies: a failure's interval spans all
                x, ratio - spread, ratio + spread, where=ratio < 2, color=color, alpha=0.12
            )
        full.axhline(expert, color="black", linewidth=1.5, label="L")
        full.set_yscale("log")
        full.set_ylim(bottom=0.5 * expert)
        full.set_title(f"{name}: average test cost")
        zoom.axhline(1.0, color="black", linewidth=1.5)
        zoom.axhspan(0.0, 1.1, color="black", alpha=0.05)  # within 10% of L
        zoom.set_ylim(0.6, 2.0)
        zoom.set_title(f"{name}: cost / L (shaded: within 10%)")
        for axis in (full, zoom):
            axis.grid(alpha=0.3, which="both")
    for axis in axes[-1]:
        axis.set_xlabel("transitions collected")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="lower center", ncol=8, fontsize=9)
    figure.tight_layout(rect=(0, 0.03, 1, 1))
    output.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(output, dpi=100)


def main() -> None:
    """Run every (panel, method, seed), print the tables, write the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=16)
    parser.add_argument("--per-round", type=int, default=1000)
    parser.add_argument("--test-episodes", type=int, default=20)
    parser.add_argument("--noise-scale", type=float, default=1.0)
    parser.add_argument("--control-noise", type=float, default=0.1)
    parser.add_argument("--state-noise", type=float, default=0.3)
    parser.add_argument("--segment", type=int, default=5)
    parser.add_argument("--regularization", type=float, default=1e-3)
    parser.add_argument("--panels", nargs="*", default=DEFAULT_PANELS, choices=list(PANELS))
    parser.add_argument("--methods", nargs="*", default=list(METHODS), choices=list(METHODS))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--output", type=Path, default=Path("docs/figure19_helicopter.png"))
    args = parser.parse_args()
    settings = {
        "per_round": args.per_round,
        "rounds": args.rounds,
        "test_episodes": args.test_episodes,
        "noise_scale": args.noise_scale,
        "control_noise": args.control_noise,
        "state_noise": args.state_noise,
        "segment": args.segment,
        "regularization": args.regularization,
    }
    print("settings:", settings, "seeds:", args.seeds)
    for name in args.panels:
        print(f"  {name}: {PANELS[name]}")
    start = time.perf_counter()
    jobs = [
        (name, method, seed, settings)
        for name in args.panels
        for method in args.methods
        for seed in range(args.seeds)
    ]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        outcomes = list(pool.map(run, jobs))
    costs: dict[str, dict[str, list[list[float]]]] = {}
    seconds: dict[str, float] = {}
    for name, method, _, values, elapsed in outcomes:
        costs.setdefault(name, {}).setdefault(method, []).append(values)
        seconds[method] = seconds.get(method, 0.0) + elapsed
    all_results = {
        name: {method: np.array(runs) for method, runs in by_method.items()}
        for name, by_method in costs.items()
    }
    experts = {
        name: test_costs(
            lambda batch, obs, t: batch.expert_actions(),
            env_kwargs(PANELS[name], args.noise_scale),
            args.test_episodes,
        )
        for name in args.panels
    }
    for name, results in all_results.items():
        print_table(name, results, experts[name], args.per_round)
    print(
        "\nseconds per method (all panels and seeds):", {k: round(v, 1) for k, v in seconds.items()}
    )
    plot(all_results, experts, args.per_round, args.output)
    print(f"wrote {args.output}; wall time {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
