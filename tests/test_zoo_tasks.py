"""The zoo covers every algorithm on the three game tasks, and their task metrics plot.

``dagger-gym train --algo X --env Y`` runs the zoo's entry for (X, Y), and falls back to the
file's ``default`` entry (MlpPolicy, no env arguments) when there is none, which silently gives
a run the reference never describes (or one that cannot start: SEARN and AggreVaTe need the
tasks' Discrete actions). So every algorithm gets an entry per task, and each entry is built
and trained for one short round here, on short episodes.
"""

from __future__ import annotations

import csv
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import BaseCallback
from support import smoke_test_kwargs

from dagger_gym.runs import make_run
from dagger_gym.trainers import ALGOS as TRAINERS
from dagger_gym.trainers import ImitationAlgorithm
from dagger_gym.zoo import available_algos, read_zoo

torch.set_num_threads(1)

# The game tasks of the reference, which the zoo promises for every algorithm (a choice of
# the zoo, not a property of the registry: the other tasks have entries where they make sense).
TASKS = ("DaggerGym/Kart-v0", "DaggerGym/Platformer-v0", "DaggerGym/Highway-v0")

ROUND_STEPS = 20

# The imitation algorithms; the model-based trainers (system identification, §4.3 and §5;
# model compression, §5.4) learn dynamics models and have entries for the helicopter (and
# finite MDPs) only.
ALGOS = [algo for algo in available_algos() if issubclass(TRAINERS[algo], ImitationAlgorithm)]
PAIRS = [(algo, env_id) for algo in ALGOS for env_id in TASKS]


def _pair_param(algo: str, env_id: str) -> Any:
    return pytest.param(algo, env_id, id=f"{algo}-{env_id}")


@pytest.mark.parametrize(("algo", "env_id"), PAIRS, ids=[f"{a}-{e}" for a, e in PAIRS])
def test_every_algorithm_has_an_entry_for_every_task(algo: str, env_id: str) -> None:
    assert env_id in read_zoo(algo), (
        f"zoo/{algo}.yml has no entry for {env_id}: `dagger-gym train --algo {algo} --env "
        f"{env_id}` would run the file's default entry."
    )


def _short_overrides(algo: str, env_id: str) -> dict[str, Any]:
    """The entry's settings with a budget of one round of short episodes."""
    entry = read_zoo(algo)[env_id]
    # Shorter episodes, merged over the entry's own: what the env class declares for that.
    short_episodes = smoke_test_kwargs(env_id)
    overrides: dict[str, Any] = {
        "steps_per_round": ROUND_STEPS,
        "n_timesteps": ROUND_STEPS,
        "n_eval_episodes": 1,
        # Merged, not replaced: discrete_steering / discrete_buttons must stay.
        "env_kwargs": {**(entry.get("env_kwargs") or {}), **short_episodes},
    }
    if "eval_env_kwargs" in entry:
        overrides["eval_env_kwargs"] = {**entry["eval_env_kwargs"], **short_episodes}
    learner_kwargs = dict(entry.get("learner_kwargs") or {})
    if entry.get("learner") == "convex_ftl":
        learner_kwargs["max_iter"] = 5
    else:
        learner_kwargs["gradient_steps"] = 5
    overrides["learner_kwargs"] = learner_kwargs
    if "horizon" in entry:  # forward training: blocks that 40-step episodes reach
        overrides.update(horizon=10, steps_per_policy=5)
    # Every visited state gets a cost vector, so that one short round has some.
    if "sample_probability" in entry:
        overrides.update(sample_probability=1.0, rollout_horizon=2)
    if entry.get("cost_estimate") == "rollout":
        overrides.update(rollout_fraction=1.0, rollout_horizon=2)
    return overrides


class _StopAtFirstStep(BaseCallback):
    def _on_step(self) -> bool:
        return False


@pytest.mark.parametrize(("algo", "env_id"), PAIRS, ids=[f"{a}-{e}" for a, e in PAIRS])
def test_every_task_entry_fits_its_own_budget(algo: str, env_id: str) -> None:
    """The entry as shipped: forward training's blocks are all trained within n_timesteps, and
    rollouts stay within 10 simulated steps per step (the trainers warn otherwise)."""
    if env_id not in read_zoo(algo):
        pytest.fail(f"zoo/{algo}.yml has no entry for {env_id}")
    if env_id == "DaggerGym/Highway-v0":
        pytest.importorskip("highway_env")
    model, n_timesteps, _ = make_run(algo, env_id, None, {"n_eval_episodes": 0}, seed=0)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", UserWarning)
            model.learn(n_timesteps, callback=_StopAtFirstStep())  # plans, then one env step
    finally:
        model.env.close()


# The one-round runs below cannot cover their plans (forward training's blocks, rollouts from
# every state); the shipped budgets are checked above.
@pytest.mark.filterwarnings("ignore:ForwardTraining has:UserWarning")
@pytest.mark.filterwarnings("ignore:.*simulated steps for:UserWarning")
@pytest.mark.parametrize(("algo", "env_id"), [_pair_param(*p) for p in PAIRS])
def test_every_task_entry_builds_and_trains_a_round(algo: str, env_id: str) -> None:
    if env_id not in read_zoo(algo):
        pytest.fail(f"zoo/{algo}.yml has no entry for {env_id}")
    if env_id == "DaggerGym/Highway-v0":
        pytest.importorskip("highway_env")
    entry = read_zoo(algo)[env_id]
    model, n_timesteps, resolved = make_run(
        algo, env_id, None, _short_overrides(algo, env_id), seed=0
    )
    try:
        assert resolved["policy"] == entry["policy"]
        for key, value in (entry.get("env_kwargs") or {}).items():
            assert model.env.get_attr("spec")[0].kwargs[key] == value, key
        model.learn(n_timesteps)
        assert model.num_timesteps == n_timesteps
        assert model.dataset is not None and len(model.dataset) > 0
        observation = model.env.reset()
        action, _ = model.predict(observation, deterministic=True)
        assert model.action_space.contains(np.asarray(action)[0]), action
    finally:
        model.env.close()


def _train_tiny_run(tmp_path: Path, env_id: str, env_kwargs: str) -> Path:
    from dagger_gym.cli import main

    argv = [
        "train",
        "--algo",
        "dagger",
        "--env",
        env_id,
        "--n-timesteps",
        "80",
        "--log-folder",
        str(tmp_path),
        "--verbose",
        "0",
        "--hyperparams",
        f"env_kwargs={env_kwargs}",
        "steps_per_round=40",
        "round_ends=steps",
        "n_eval_episodes=2",
    ]
    assert main(argv) == 0
    return tmp_path / "dagger" / f"{env_id.replace('/', '-')}_1"


@pytest.mark.parametrize(
    ("env_id", "env_kwargs", "metric"),
    [
        ("DaggerGym/Kart-v0", "{max_steps: 40}", "eval/falls_per_lap"),
        ("DaggerGym/Platformer-v0", "{stage_length: 400, max_steps: 40}", "eval/distance"),
    ],
    ids=["kart-falls_per_lap", "platformer-distance"],
)
def test_plot_draws_the_task_metric(tmp_path: Path, env_id: str, env_kwargs: str, metric: str):
    from dagger_gym.cli import main

    run = _train_tiny_run(tmp_path, env_id, env_kwargs)
    with open(run / "progress.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert [row[metric] != "" for row in rows] == [True, True], "one value per round"
    output = tmp_path / "curve.png"
    assert main(["plot", str(run), "--metric", metric, "--output", str(output)]) == 0
    assert output.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_names_the_columns_for_a_metric_the_task_does_not_log(tmp_path: Path, capsys):
    from dagger_gym.cli import main

    run = _train_tiny_run(tmp_path, "DaggerGym/Kart-v0", "{max_steps: 40}")
    output = tmp_path / "curve.png"
    assert main(["plot", str(run), "--metric", "eval/distance", "--output", str(output)]) == 2
    assert "eval/falls_per_lap" in capsys.readouterr().err
    assert not output.exists()
