"""Subspace identification from histories (reference §5.2, Algorithm 5.3)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from dagger_gym.sysid import ControlTask, Transitions, evaluate_controller
from dagger_gym.sysid.subspace import HistoryController, SubspaceModel, segments
from dagger_gym.trainers import (
    ALGOS,
    BatchSubspaceID,
    DAggerSubspaceID,
    ModelFileError,
)

HIDDEN = {"delay": 1, "observe_pending": False}
HOVER = "DaggerGym/HelicopterHover-v0"


def _hidden_trainer(cls: Any = DAggerSubspaceID, **kwargs: Any) -> Any:
    settings: dict[str, Any] = {
        "env_kwargs": HIDDEN,
        "model_kwargs": {"past": 1, "future": 2},
        "transitions_per_round": 1000,
        "n_eval_episodes": 5,
        "seed": 0,
    }
    settings.update(kwargs)
    return cls(env=HOVER, **settings)


def _double_integrator(n_steps: int, rng: np.random.Generator) -> Transitions:
    """Position observed, velocity hidden: p' = p + 0.1 v, v' = v + 0.1 a (+ noise)."""
    p, v = 0.0, 0.0
    data = Transitions(1, 1)
    rows: dict[str, list[Any]] = {"states": [], "controls": [], "next": [], "steps": []}
    for t in range(n_steps):
        if t % 50 == 0:
            p, v = rng.normal(), rng.normal()
        a = -p - v + rng.normal()
        p_next, v = p + 0.1 * v, v + 0.1 * a + 0.01 * rng.normal()
        rows["states"].append([p])
        rows["controls"].append([a])
        rows["next"].append([p_next])
        rows["steps"].append(t % 50)
        p = p_next
    data.states, data.controls = np.array(rows["states"]), np.array(rows["controls"])
    data.next_states, data.steps = np.array(rows["next"]), np.array(rows["steps"])
    return data


def test_episodes_are_read_back_from_the_order_of_collection() -> None:
    states = np.arange(6.0)[:, None]
    next_states = states + 1
    next_states[2] = 9.0  # the episode ends: row 3 does not start where row 2 went
    steps = np.array([0, 1, 2, 0, 1, 2])
    assert segments(states, next_states, steps) == [slice(0, 3), slice(3, 6)]
    assert segments(states, states + 1, np.array([0, 1, 2, 3, 4, 5])) == [slice(0, 6)]


def test_a_hidden_velocity_is_recovered_from_the_history() -> None:
    data = _double_integrator(3000, np.random.default_rng(0))
    model = SubspaceModel(1, 1, past=3, future=3)
    model.update(data.states, data.controls, data.next_states, data.steps)
    assert model.latent_dim == 2  # position and velocity; the SVD drops the rest
    assert model.singular_values[2] < 1e-2 * model.singular_values[0]
    test = _double_integrator(1000, np.random.default_rng(1))
    error = model.prediction_error(test.states, test.controls, test.next_states, test.steps)
    assert error < 3e-4  # the next position to within about a centimetre
    one_step = SubspaceModel(1, 1, past=1, future=1)  # no history: the velocity is lost
    one_step.update(data.states, data.controls, data.next_states, data.steps)
    lost = one_step.prediction_error(test.states, test.controls, test.next_states, test.steps)
    assert lost > 10 * error


def test_statistics_make_a_round_cost_the_same_and_files_round_trip() -> None:
    data = _double_integrator(2000, np.random.default_rng(2))
    whole = SubspaceModel(1, 1)
    whole.update(data.states, data.controls, data.next_states, data.steps)
    rounds = SubspaceModel(1, 1)
    for part in (slice(0, 1000), slice(1000, 2000)):  # whole episodes of 50
        rounds.update(
            data.states[part], data.controls[part], data.next_states[part], data.steps[part]
        )
    np.testing.assert_allclose(rounds.moments, whole.moments)
    np.testing.assert_allclose(rounds.A, whole.A)
    again = SubspaceModel.from_arrays(rounds.to_arrays())
    np.testing.assert_allclose(again.projection, rounds.projection)
    with pytest.raises(ValueError, match="rank_tol must be in"):
        SubspaceModel(1, 1, rank_tol=2.0)
    with pytest.raises(ValueError, match="one length each"):
        whole.update(data.states, data.controls[:-1], data.next_states, data.steps)


def test_dagger_subspace_flies_the_hidden_delay_and_needs_its_state() -> None:
    trainer = _hidden_trainer().learn(2000)
    env = gym.make(HOVER, **HIDDEN)
    task = ControlTask.from_env(env)
    expert = evaluate_controller(
        env, lambda e, o, t: e.unwrapped.expert_action(), 10, 123, task.horizon
    )
    assert trainer.round_history[-1]["latent_dim"] >= 12
    assert np.isfinite(trainer.round_history[-1]["online_loss"])
    policy = trainer.policy
    assert isinstance(policy, HistoryController)
    kept = evaluate_controller(env, lambda e, o, t: policy(o, t), 10, 123, task.horizon)

    def forgetful(e: Any, obs: np.ndarray, t: int) -> np.ndarray:
        return np.asarray(trainer.predict(obs, state=None)[0], dtype=np.float64)

    dropped = evaluate_controller(env, forgetful, 10, 123, task.horizon)
    assert kept["failures"] == 0 and kept["mean_cost"] < 1.2 * expert["mean_cost"]
    assert dropped["mean_cost"] > 1.5 * kept["mean_cost"]  # the pending control is lost


def test_recurrent_predict_carries_the_window_per_env() -> None:
    trainer = _hidden_trainer(transitions_per_round=500, n_eval_episodes=0).learn(500)
    envs = [gym.make(HOVER, **HIDDEN) for _ in range(2)]
    obs = np.stack([env.reset(seed=i)[0] for i, env in enumerate(envs)])
    actions, state = trainer.predict(obs, None, episode_start=np.array([True, True]))
    assert actions.shape == (2, 4) and state.shape == (2, 4)  # past=1: the last action
    np.testing.assert_allclose(state, actions, atol=1e-6)
    single, _ = trainer.predict(obs[1], state[1:], episode_start=np.array([False]))
    both, _ = trainer.predict(obs, state, episode_start=np.array([True, False]))
    np.testing.assert_allclose(both[1], single, atol=1e-6)
    np.testing.assert_allclose(both[0], actions[0], atol=1e-6)  # restarted
    with pytest.raises(ValueError, match="pass back the state predict"):
        trainer.predict(obs, np.zeros((2, 3)))


def test_batch_collects_from_nu_only_and_files_resume(tmp_path: Any) -> None:
    trainer = _hidden_trainer(BatchSubspaceID, n_eval_episodes=2, checkpoint_dir=tmp_path)
    trainer.learn(2000)
    assert trainer.round_history[-1]["policy_fraction"] == 0.0
    resumed = BatchSubspaceID.resume(tmp_path, env=HOVER, env_kwargs=HIDDEN)
    assert resumed._round == 2 and len(resumed.dataset) == 2000
    obs = gym.make(HOVER, **HIDDEN).reset(seed=0)[0]
    np.testing.assert_allclose(resumed.predict(obs)[0], trainer.predict(obs)[0], atol=1e-6)
    np.testing.assert_allclose(resumed.model.moments, trainer.model.moments)
    resumed.learn(1000)
    assert resumed._round == 3 and len(resumed.dataset) == 3000
    with pytest.raises(ModelFileError, match="not a DAggerSubspaceID"):
        DAggerSubspaceID.load(tmp_path / "model.zip")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"model_class": "LinearModel"}, "learns a SubspaceModel"),
        ({"model_kwargs": {"pasts": 2}}, "unknown model_kwargs"),
        ({"env": "DaggerGym/HelicopterFunnel-v0"}, "target must be constant"),
    ],
)
def test_bad_arguments_name_the_fix(kwargs: dict[str, Any], match: str) -> None:
    settings: dict[str, Any] = {"env": HOVER, **kwargs}
    with pytest.raises(ValueError, match=match):
        DAggerSubspaceID(**settings)


def test_the_command_line_names_them() -> None:
    assert ALGOS["dagger-subspace"] is DAggerSubspaceID
    assert ALGOS["batch-subspace"] is BatchSubspaceID
