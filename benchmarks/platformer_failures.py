"""Why a DAgger policy dies on ``DaggerGym/Platformer-v0``: its errors per button and its deaths.

Figure 8's DAgger policies (``benchmarks/figure8_platformer.py``) fall short of the planner,
which finishes every stage. This script trains runs of a zoo entry (D0 by default: ``dagger``,
the zoo's linear SVM per button; ``--variant mlp`` for an MLP on the same features), one per
``--seeds``, for ``--rounds`` rounds of ``--samples`` labels, then prints for each:

- the learner's accuracy per button (left, right, jump, speed) on its own aggregated dataset D
  (the online loss it could not drive to zero), and its recall of the expert's jump presses;
- the ends of ``--stages`` held-out stages (``reset(seed=30_000 + k)``, other stages than the
  figure's): finished, fallen into a pit, killed by an enemy, or out of time;
- for each death, whether the learner and the expert (asked at the learner's own states)
  disagreed on the jump button in the last 3 decisions, and the last 6 (learner, expert)
  button ints (bits: 1 left, 2 right, 4 jump, 8 speed; 10 = right+speed, 14 = right+speed+jump).

Measured with the reference's class (``--overrides '{"n_envs": 1}'``, one stage at a time), 10
rounds of 1,500 labels, ``--seeds 0 1 2 3``, ``--env-kwargs`` as in the table, 40 stages; about
a minute per seed on one core. A single seed says little: two seeds of the same setting differ
by up to 800 units.

| setting | mean distance (4 seeds) | finished / 40 | jump right on D |
| --- | --- | --- | --- |
| the reference's features (``'{"enemy_features": false}'``) | 2,812 | 15.8 | 0.966-0.970 |
| the zoo's: with the nearest enemy's bits (``enemy_features=True``) | 3,266 | 21.0 | 0.972-0.978 |
| also the player's position inside its tile and its speeds, binned | 3,095 (3 seeds) | 20.7 | |
| the two nearest enemies | 3,152 | 21.8 | |
| the nearest enemy and the next gap's edge and width | 3,015 | 21.8 | |

(The last three rows came from an observation wrapper written for the comparison, not shipped.)

With the reference's features alone, left, right and speed are right on more than 99% of D
and the jump button on about 97%, and the deaths follow jump errors (seed 0: 23 of 25 deaths
had a jump disagreement in their last 3 decisions; 16 of them by an enemy): the learner runs on
(10) where the expert jumps or keeps holding the jump (14), or jumps a decision early. The tile
grid places an enemy only to the tile, while when to jump over or onto it depends on where
inside the tile it is and which way it walks; the nearest enemy's bits (half a tile, and its
direction) cut the enemy deaths of seed 0 from 16 to 5 and raised the mean distance by 16%
over 4 seeds, so the zoo turns them on for every method. Also tried with the reference's
features, one seed each (within the seeds' spread): 4,000 gradient steps a round (2,868
against 2,827), the reference's 22x22 grid (2,501), an expert with two decisions of slack
(``planner_slack=2``: 2,502).

The policy class, then (``enemy_features=True``, seeds 0 and 1, 40 stages, one env per run):

| policy, labels | mean distance | finished / 40 | jump right on D |
| --- | --- | --- | --- |
| linear SVMs, 10 x 1,500 | 3,371 | 23.0 | 0.975-0.978 |
| MLP 256x256, 10 x 1,500 | 3,345 | 26.5 | 0.991-0.993 |
| linear SVMs, 20 x 5,000 (the reference's protocol) | 3,304 | 23.5 | 0.959-0.963 |
| MLP 256x256, 20 x 5,000 (seed 0) | 3,824 | 33 | 0.986 |

(The MLP rows: ``--variant mlp --overrides '{"n_envs": 1, "policy_kwargs": {"net_arch": [256,
256]}, "learning_rate": 0.001, "learner_kwargs": {"gradient_steps": 1000, "batch_size":
256}}'``, with ``--rounds 20 --samples 5000`` for the reference's protocol.) At 15,000 labels
the classes tie. With more data the linear SVMs fit D worse (the jump button from 97.8% to
96%), as DAgger's guarantee allows (a good policy or a high training error, reference §4.1),
while the MLP keeps fitting it. On Figure 8's protocol (3 seeds, 40 stages, 8 stages side by
side) the two classes end level for DAgger (D0 3,497 linear, 3,460 MLP, last 5 rounds) and the
MLP helps supervised learning more (2,310 to 2,854), so the zoo keeps the reference's class and
offers the MLP as ``@mlp``.

    python benchmarks/platformer_failures.py [--algo dagger] [--rounds 10] [--samples 1500]
        [--stages 40] [--seeds 0 1 2 3] [--env-kwargs '{"grid_size": 22}']
        [--learner-kwargs '{"gradient_steps": 4000, "batch_size": 256}']
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

ENV_ID = "DaggerGym/Platformer-v0"
STAGE_SEED = 30_000
"""Held-out stage k is ``reset(seed=STAGE_SEED + k)``."""
_BUTTON_WEIGHTS = np.array([1, 2, 4, 8])
JUMP = 2
"""The jump button's index in the MultiBinary(4) action."""


def buttons(action: Any) -> int:
    """A MultiBinary(4) action as its button int."""
    return int((np.asarray(action, dtype=int) * _BUTTON_WEIGHTS).sum())


def train(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    """One run of the zoo entry, as Figure 8 runs it but without evaluation inside.

    Returns:
        The trained model and the env arguments it trained with (the zoo's, updated by
        ``--env-kwargs``).
    """
    import torch

    from dagger_gym.runs import make_run

    torch.set_num_threads(1)
    overrides: dict[str, Any] = {
        "steps_per_round": args.samples,
        "n_timesteps": args.rounds * args.samples,
        "n_eval_episodes": 0,
    }
    if args.learner_kwargs:
        overrides["learner_kwargs"] = args.learner_kwargs
    overrides.update(args.overrides)
    model, n_timesteps, resolved = make_run(
        args.algo,
        ENV_ID,
        args.variant,
        overrides,
        seed=args.seed,
        env_kwargs_update=args.env_kwargs,
    )
    model.learn(n_timesteps)
    return model, {**(resolved.get("env_kwargs") or {}), **args.env_kwargs}


def dataset_accuracy(model: Any, limit: int = 6000) -> tuple[np.ndarray, float]:
    """Accuracy per button on (the first ``limit`` rows of) D, and the recall of jump presses."""
    observations = model.dataset.observations[:limit]
    labels = model.dataset.actions[:limit].astype(int)
    predicted, _ = model.predict(observations, deterministic=True)
    predicted = np.asarray(predicted, dtype=int)
    pressed = labels[:, JUMP] == 1
    recall = float((predicted[pressed, JUMP] == 1).mean()) if pressed.any() else float("nan")
    return (predicted == labels).mean(axis=0), recall


def stage_ends(
    model: Any, env_kwargs: dict[str, Any], stages: int
) -> tuple[dict[str, int], list[float], list]:
    """Fly the learner on the held-out stages; how each ended, distances, deaths' last actions."""
    env = gym.make(ENV_ID, **env_kwargs).unwrapped
    ends = {"finished": 0, "pit": 0, "enemy": 0, "out of time": 0}
    distances: list[float] = []
    deaths: list[list[tuple[int, int]]] = []
    for k in range(stages):
        observation, _ = env.reset(seed=STAGE_SEED + k)
        history: list[tuple[int, int]] = []
        while True:
            action, _ = model.predict(observation, deterministic=True)
            history.append((buttons(action), buttons(env.expert_action())))
            observation, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        distances.append(float(info["distance"]))
        if info["finished"]:
            ends["finished"] += 1
        elif not terminated:
            ends["out of time"] += 1
        else:
            ends["pit" if env._physics[1] < 0 else "enemy"] += 1  # y below the ground: a gap
            deaths.append(history[-6:])
    return ends, distances, deaths


def main() -> None:
    """Train, then print the per-button accuracy on D and how the held-out stages ended."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", default="dagger")
    parser.add_argument("--variant", default=None)
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--samples", type=int, default=1500)
    parser.add_argument("--stages", type=int, default=40)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--env-kwargs", type=json.loads, default={})
    parser.add_argument("--learner-kwargs", type=json.loads, default={})
    parser.add_argument(
        "--overrides",
        type=json.loads,
        default={},
        help='other hyperparameters over the zoo entry, as JSON: {"policy": "MlpPolicy"}',
    )
    parser.add_argument("--deaths", type=int, default=5, help="deaths printed per seed")
    args = parser.parse_args()
    import dagger_gym  # noqa: F401  (registers the ids)

    means, finished = [], []
    for seed in args.seeds:
        args.seed = seed
        start = time.perf_counter()
        model, env_kwargs = train(args)
        trained = time.perf_counter() - start
        accuracy, recall = dataset_accuracy(model)
        ends, distances, deaths = stage_ends(model, env_kwargs, args.stages)
        late = sum(any((a >> 2 & 1) != (e >> 2 & 1) for a, e in death[-3:]) for death in deaths)
        means.append(float(np.mean(distances)))
        finished.append(ends["finished"])
        print(f"{args.algo} {args.variant or ''} seed {seed}, {len(model.dataset):,} labels")
        print(f"  trained in {trained:.0f} s; env_kwargs {env_kwargs}")
        print("  accuracy on D (left, right, jump, speed):", np.round(accuracy, 4))
        print(f"  recall of the expert's jump presses on D: {recall:.3f}")
        print(f"  {args.stages} held-out stages: mean distance {means[-1]:,.0f}; {ends}")
        print(
            f"  deaths with a jump disagreement in their last 3 decisions: {late} of {len(deaths)}"
        )
        for death in deaths[: args.deaths]:
            print("    last (learner, expert):", death)
    if len(args.seeds) > 1:
        print(
            f"over seeds {args.seeds}: mean distance {np.mean(means):,.0f} (seeds: "
            f"{', '.join(f'{m:,.0f}' for m in means)}), finished {np.mean(finished):.1f} of "
            f"{args.stages}"
        )


if __name__ == "__main__":
    main()
