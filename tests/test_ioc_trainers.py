"""IOC with unknown dynamics on the round loop: DAggerIOC, BatchIOC, OracleIOC (Algorithm 5.4)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from dagger_gym.envs.rover import RoverEnv
from dagger_gym.trainers import ALGOS, BatchIOC, DAggerIOC, ModelFileError, OracleIOC

ROVER = "DaggerGym/Rover-v0"
SMALL = {"n_maps": 3}
"""Three sites per split: a round's IOC solve is over three maps."""


def _trainer(cls: Any = DAggerIOC, **kwargs: Any) -> Any:
    settings: dict[str, Any] = {
        "n_demonstrations": 12,
        "transitions_per_round": 200,
        "seed": 0,
        "env_kwargs": SMALL,
    }
    settings.update(kwargs)
    return cls("maxent", ROVER, **settings)


def _counts(trainer: Any) -> np.ndarray:
    data = trainer.dataset
    counts = np.zeros(trainer.model.counts.shape)
    np.add.at(counts, tuple(a[:, 0].astype(int) for a in (data.states, data.controls,
                                                           data.next_states)), 1.0)  # fmt: skip
    return counts


def test_dagger_learns_the_model_from_every_transition_and_logs_the_reduction():
    trainer = _trainer().learn(400)
    history = trainer.round_history
    assert [row["round"] for row in history] == [1, 2]
    assert all(np.isfinite(row["online_loss"]) and row["feature_error"] >= 0 for row in history)
    assert all(row["eval_test_cost_ratio"] >= 0.99 for row in history)  # no better than L
    assert np.array_equal(np.unique(trainer.dataset.rounds), [0, 1, 2])  # demonstrations: 0
    np.testing.assert_array_equal(trainer.model.counts, _counts(trainer))


def test_batch_keeps_the_demonstrations_model_and_oracle_the_true_one():
    batch = _trainer(BatchIOC).learn(400)
    demonstrations = batch.dataset.select(batch.dataset.rounds == 0)
    assert len(batch.dataset) > len(demonstrations)  # its rounds ran its policy
    kept = np.zeros(batch.model.counts.shape)
    np.add.at(kept, tuple(a[:, 0].astype(int) for a in (demonstrations.states,
              demonstrations.controls, demonstrations.next_states)), 1.0)  # fmt: skip
    np.testing.assert_array_equal(batch.model.counts, kept)
    oracle = _trainer(OracleIOC).learn(200)
    env = RoverEnv(n_maps=3)
    np.testing.assert_allclose(oracle._problems()[0].P, env.transition_matrix(index=0))


def test_a_killed_run_resumes_from_its_pickle_free_files(tmp_path):
    first = _trainer(checkpoint_dir=tmp_path).learn(400)
    resumed = DAggerIOC.resume(tmp_path, env=ROVER, env_kwargs=SMALL)
    assert resumed._round == 2 and len(resumed.dataset) == len(first.dataset)
    np.testing.assert_allclose(resumed.weights, first.weights)
    np.testing.assert_array_equal(resumed.model.counts, first.model.counts)
    resumed.learn(200)
    assert resumed._round == 3
    with pytest.raises(ModelFileError, match="not a BatchIOC"):
        BatchIOC.load(tmp_path / "model.zip")


def test_the_policy_is_a_plan_per_site_run_with_act():
    trainer = _trainer().learn(200)
    env = RoverEnv(n_maps=3)
    env.reset(seed=0, options={"map": 2})
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(trainer.act(env))
        done = terminated or truncated
    assert info["task_metrics"]["reached_goal"] == 1.0
    with pytest.raises(ValueError, match="call trainer.act"):
        trainer.predict(np.zeros(42, np.float32))


def test_bad_arguments_name_the_fix():
    with pytest.raises(ValueError, match="must be one of"):
        DAggerIOC("entropy", ROVER)
    with pytest.raises(ValueError, match="runs on DaggerGym/Rover-v0"):
        DAggerIOC("maxent", "CartPole-v1")
    assert ALGOS["dagger-ioc"] is DAggerIOC and ALGOS["oracle-ioc"] is OracleIOC
