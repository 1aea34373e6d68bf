"""System identification: FTRL models, controllers, and DAgger / Batch / Abbeel (reference §4.3).

The test system (:mod:`sysid_support`) has the helicopter's interface; the last tests run the
helicopter itself.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from sysid_support import PointMassTask

from dagger_gym.control import dlqr
from dagger_gym.sysid import (
    AffineController,
    ControlTask,
    LinearModel,
    NeuralModel,
    TargetExploration,
    TimeVaryingLinearModel,
    Transitions,
    collect,
    make_exploration,
    solve_controller,
)
from dagger_gym.trainers.sysid import AbbeelSysID, BatchSysID, DAggerSysID

torch.set_num_threads(1)


def random_transitions(n: int, m: int, count: int, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    A, B, c = rng.normal(size=(n, n)) * 0.3, rng.normal(size=(n, m)), rng.normal(size=n)
    x, u = rng.normal(size=(count, n)), rng.normal(size=(count, m))
    x_next = x @ A.T + u @ B.T + c + 0.01 * rng.normal(size=(count, n))
    return x, u, x_next, A, B, c


def ridge(x: np.ndarray, u: np.ndarray, x_next: np.ndarray, lam: float, prior=None) -> np.ndarray:
    z = np.hstack([x, u, np.ones((len(x), 1))])
    W0 = np.zeros((z.shape[1], x_next.shape[1])) if prior is None else prior.T
    return np.linalg.solve(z.T @ z + lam * np.eye(z.shape[1]), z.T @ x_next + lam * W0).T


# ---------------------------------------------------------------------- models
def test_ftrl_equals_batch_ridge_and_statistics_stay_constant() -> None:
    x, u, x_next, *_ = random_transitions(5, 2, 900, seed=0)
    model = LinearModel(5, 2, regularization=0.7)
    sizes = []
    for chunk in np.array_split(np.arange(900), 6):
        model.update(x[chunk], u[chunk], x_next[chunk])
        sizes.append(sum(a.nbytes for a in model.to_arrays().values()))
        seen = chunk[-1] + 1
        np.testing.assert_allclose(model.weights, ridge(x[:seen], u[:seen], x_next[:seen], 0.7))
    assert len(set(sizes)) == 1  # the statistics do not grow with the data
    assert model.n_transitions == 900


def test_prior_regularises_toward_the_prior_model() -> None:
    x, u, x_next, A, B, c = random_transitions(3, 1, 40, seed=1)
    prior = (A + 0.1, B, c)
    model = LinearModel(3, 1, regularization=50.0, prior=prior)
    model.update(x, u, x_next)
    np.testing.assert_allclose(
        model.weights, ridge(x, u, x_next, 50.0, np.hstack([A + 0.1, B, c[:, None]]))
    )
    # With no data the model is the prior itself.
    np.testing.assert_allclose(LinearModel(3, 1, prior=prior).linearize()[0], A + 0.1)


def test_time_varying_model_fits_each_step_and_smooths() -> None:
    x, u, x_next, *_ = random_transitions(3, 2, 300, seed=2)
    steps = np.arange(300) % 4
    model = TimeVaryingLinearModel(3, 2, horizon=4, regularization=0.1)
    model.update(x[:150], u[:150], x_next[:150], steps[:150])
    model.update(x[150:], u[150:], x_next[150:], steps[150:])
    for t in range(4):
        at = steps == t
        np.testing.assert_allclose(model.weights[t], ridge(x[at], u[at], x_next[at], 0.1))
    pred = model.predict(x[:5], u[:5], steps[:5])
    A, B, c = model.linearize(int(steps[3]))
    np.testing.assert_allclose(pred[3], A @ x[3] + B @ u[3] + c)
    smooth = TimeVaryingLinearModel(3, 2, horizon=4, regularization=0.1, smoothing=1)
    smooth.update(x, u, x_next, steps)
    pooled = (steps == 1) | (steps == 2) | (steps == 3)
    weights = np.where(steps == 2, 1.0, 0.5)[pooled]
    z = np.hstack([x, u, np.ones((300, 1))])[pooled]
    expected = np.linalg.solve(
        (z * weights[:, None]).T @ z + 0.1 * np.eye(6), (z * weights[:, None]).T @ x_next[pooled]
    ).T
    np.testing.assert_allclose(smooth.weights[2], expected)


def test_linear_model_learns_the_true_system_from_exploration() -> None:
    env = PointMassTask(axes=2)
    trainer = BatchSysID(
        "LinearModel",
        env,
        exploration="en",
        transitions_per_round=1000,
        n_eval_episodes=0,
        seed=0,
        model_kwargs={"regularization": 1e-6},
    )
    trainer.learn(3000)
    A, B, c = trainer.model.linearize()
    np.testing.assert_allclose(A, env.A, atol=0.02)
    np.testing.assert_allclose(B, env.B, atol=0.02)
    np.testing.assert_allclose(c, env.drift, atol=0.02)


def test_neural_model_trains_with_the_library_learner() -> None:
    x, u, x_next, *_ = random_transitions(3, 1, 2000, seed=3)
    model = NeuralModel(3, 1, hidden=(32,), learner_kwargs={"gradient_steps": 300}, seed=0)
    before = model.prediction_error(x, u, x_next)
    model.update(x[:1000], u[:1000], x_next[:1000])
    model.update(x[1000:], u[1000:], x_next[1000:])
    after = model.prediction_error(x, u, x_next)
    assert after < 0.2 * before
    assert len(model.dataset) == 2000
    A, B, c = model.linearize(0, x[0], u[0])
    np.testing.assert_allclose(A @ x[0] + B @ u[0] + c, model.predict(x[0], u[0]), atol=1e-5)
    copy = NeuralModel.from_arrays(model.to_arrays())
    np.testing.assert_allclose(copy.predict(x[:10], u[:10]), model.predict(x[:10], u[:10]))


# ---------------------------------------------------------------------- controllers
def test_controller_from_the_true_model_is_the_expert() -> None:
    env = PointMassTask(axes=2)
    task = ControlTask.from_env(env)
    model = LinearModel(4, 2, prior=(env.A, env.B, env.drift), regularization=1e9)
    controller = solve_controller(model, task)
    # The drift makes u_ref non-zero; the steady state of the true model is the target itself.
    K, _ = dlqr(env.A, env.B, env.Q, env.R)
    x = np.array([0.3, -0.2, 0.1, 0.05])
    np.testing.assert_allclose(controller(x, 0), np.clip(env.u_ref[0] - K @ x, -1, 1), atol=1e-6)
    moving = PointMassTask(axes=1, moving=True)
    tv_model = TimeVaryingLinearModel(
        2, 1, moving.horizon, regularization=1e9, prior=(moving.A, moving.B, moving.drift)
    )
    tv = solve_controller(tv_model, ControlTask.from_env(moving))
    moving.reset(seed=0)
    for _ in range(7):
        moving.step(moving.expert_action())
    np.testing.assert_allclose(tv(moving.state, moving.t), moving.expert_action(), atol=1e-5)


def test_steady_state_accounts_for_a_wrong_affine_term() -> None:
    env = PointMassTask(axes=1)
    task = ControlTask.from_env(env)
    biased = env.drift + np.array([0.0, 0.02])  # the model believes in an extra push
    controller = solve_controller(
        LinearModel(2, 1, prior=(env.A, env.B, biased), regularization=1e9), task
    )
    # In the biased model the controller's fixed point is the target: it cancels the push.
    x = env.x_ref[0]
    u = controller(x, 0)
    np.testing.assert_allclose(env.A @ x + env.B @ u + biased, x, atol=1e-9)


def test_controller_predict_and_round_trip() -> None:
    controller = AffineController(np.ones((3, 1, 2)), np.arange(3.0)[:, None], [-1.0], [1.0])
    obs = np.zeros((2, 2))
    actions, state = controller.predict(obs)
    np.testing.assert_allclose(actions, [[0.0], [0.0]])
    actions, state = controller.predict(obs, state, episode_start=np.array([False, True]))
    np.testing.assert_allclose(actions, [[1.0], [0.0]])
    np.testing.assert_array_equal(state, [2, 1])
    copy = AffineController.from_arrays(controller.to_arrays())
    np.testing.assert_allclose(copy(np.ones(2), 5), controller(np.ones(2), 5))


# ---------------------------------------------------------------------- trainers
def test_dagger_reaches_the_expert_on_the_linear_system() -> None:
    env = PointMassTask(axes=2)
    trainer = DAggerSysID(
        "LinearModel", env, exploration="en", transitions_per_round=400, n_eval_episodes=20, seed=0
    )
    trainer.learn(2000)
    expert = trainer.evaluate_expert()["mean_cost"]
    assert trainer.best_cost <= 1.1 * expert
    assert len(trainer.policies) == len(trainer.round_history) == 5
    history = trainer.round_history
    assert [h["transitions"] for h in history] == [400, 800, 1200, 1600, 2000]
    assert history[0]["policy_fraction"] == 0 and history[1]["policy_fraction"] == 0.5
    assert history[-1]["online_loss"] < history[0]["online_loss"]


def test_time_varying_dagger_tracks_a_moving_target() -> None:
    env = PointMassTask(axes=1, moving=True)
    trainer = DAggerSysID(
        "auto",
        env,
        exploration="en",
        transitions_per_round=1000,
        n_eval_episodes=10,
        seed=0,
        model_kwargs={"smoothing": 3},
    )
    assert isinstance(trainer.model, TimeVaryingLinearModel)
    trainer.learn(3000)
    assert trainer.best_cost <= 1.1 * trainer.evaluate_expert()["mean_cost"]


def _final_costs(trainer_class: type, seed: int) -> float:
    env = PointMassTask(axes=1, wind=0.8, start=0.0, wind_from=0.5, horizon=100)
    trainer = trainer_class(
        "LinearModel",
        env,
        exploration="t",
        exploration_kwargs={"state_std": 1.0, "noise_std": 0.3},
        transitions_per_round=300,
        n_eval_episodes=10,
        seed=seed,
        return_best=False,
    )
    trainer.learn(1800)
    return trainer.round_history[-1]["eval_mean_cost"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dagger_beats_batch_where_the_linear_class_cannot_fit_everywhere(seed: int) -> None:
    # The reference's Figure 19 claim: a broad nu_t reaches the wind far from the target, so a
    # linear fit to it alone is biased where the controller flies (near the target); DAgger's
    # own-state data pull the fit toward that region.
    dagger, batch = _final_costs(DAggerSysID, seed), _final_costs(BatchSysID, seed)
    assert dagger < 0.8 * batch


def test_abbeel_starts_from_the_expert_then_runs_its_policy() -> None:
    env = PointMassTask(axes=1)
    trainer = AbbeelSysID("LinearModel", env, transitions_per_round=200, n_eval_episodes=5, seed=0)
    trainer.learn(600)
    fractions = [h["policy_fraction"] for h in trainer.round_history]
    assert fractions == [0.0, 1.0, 1.0]
    assert trainer.exploration.name == "e"


def test_seeded_runs_are_identical_and_save_load_round_trips(tmp_path: Any) -> None:
    def run() -> DAggerSysID:
        return DAggerSysID(
            "LinearModel",
            PointMassTask(axes=1),
            exploration="t",
            transitions_per_round=150,
            n_eval_episodes=3,
            seed=4,
        ).learn(450)

    first, second = run(), run()
    np.testing.assert_array_equal(first.dataset.states, second.dataset.states)
    np.testing.assert_array_equal(first.model.weights, second.model.weights)
    path = first.save(tmp_path / "model.zip")
    assert path.name == "model.zip"
    loaded = DAggerSysID.load(path)
    obs = np.random.default_rng(0).normal(size=(4, 2))
    np.testing.assert_allclose(loaded.predict(obs)[0], first.predict(obs)[0])
    np.testing.assert_allclose(loaded.model.weights, first.model.weights)
    assert loaded.round_history == first.round_history
    first.save_dataset(tmp_path / "dataset.npz")
    data = Transitions.load(tmp_path / "dataset.npz")
    np.testing.assert_array_equal(data.next_states, first.dataset.next_states)
    with pytest.raises(ValueError, match="not a BatchSysID"):
        BatchSysID.load(path)


def test_checkpoints_are_written_each_round(tmp_path: Any) -> None:
    DAggerSysID(
        "LinearModel",
        PointMassTask(axes=1),
        transitions_per_round=100,
        n_eval_episodes=1,
        seed=0,
        checkpoint_dir=tmp_path,
    ).learn(200)
    assert (tmp_path / "model.zip").is_file() and (tmp_path / "dataset.npz").is_file()
    assert len(Transitions.load(tmp_path / "dataset.npz")) == 200


# ---------------------------------------------------------------------- exploration
def test_target_exploration_starts_near_the_target_at_varied_steps() -> None:
    env = PointMassTask(axes=2, moving=True)
    nu = TargetExploration(noise_std=0.2, state_std=[0.05, 0.05, 0.01, 0.01], segment_length=3)
    data, _ = collect(env, nu, 600, np.random.default_rng(0), env.horizon, start=nu.start)
    assert len(data) == 600 and len(env.starts) >= 200
    assert len(set(env.starts)) > 0.8 * env.horizon  # uniform over the horizon's steps
    # Segments of min(3, steps left) transitions, each at consecutive steps from its start t,
    # from a state drawn about x_ref(t) (no episode fails: the target is far from the bounds).
    lengths = [min(3, env.horizon - t) for t in env.starts]
    firsts = np.cumsum([0, *lengths])[:-1]
    firsts = firsts[firsts < len(data)]
    np.testing.assert_array_equal(data.steps[firsts], env.starts[: len(firsts)])
    spans = zip(env.starts, lengths, strict=True)
    expected_steps = np.concatenate([t + np.arange(n) for t, n in spans])
    np.testing.assert_array_equal(data.steps, expected_steps[: len(data)])
    deviation = (data.states[firsts] - env.x_ref[data.steps[firsts]]) / nu.state_std
    assert np.abs(deviation).max() < 5 and 0.8 < deviation.std() < 1.2
    noise = (data.controls - env.u_ref[data.steps]) / 0.2
    assert abs(noise.mean()) < 0.1 and 0.9 < noise.std() < 1.1


def test_target_exploration_starts_the_helicopter_on_the_funnel() -> None:
    helicopter = pytest.importorskip("dagger_gym.envs.helicopter")
    env = helicopter.HelicopterEnv(task="funnel")
    nu = TargetExploration(state_std=0.0, segment_length=2)
    rng = np.random.default_rng(1)
    for _ in range(5):
        obs, t, length = nu.start(env, rng, env.horizon)
        np.testing.assert_allclose(obs, env.target(t)[0], atol=1e-9)
        assert length == min(2, env.horizon - t)
        np.testing.assert_array_equal(env.target()[0], env.target(t)[0])  # now at step t


def test_target_exploration_bad_arguments() -> None:
    with pytest.raises(ValueError, match="state_std"):
        TargetExploration(state_std=-0.1)
    with pytest.raises(ValueError, match="state_std"):
        TargetExploration(state_std=[[0.1]])
    with pytest.raises(ValueError, match="segment_length"):
        TargetExploration(segment_length=0)
    with pytest.raises(ValueError, match="takes"):
        make_exploration("t", segment=3)
    env = PointMassTask(axes=1)
    with pytest.raises(ValueError, match="3 entries; the observation has 2"):
        TargetExploration(state_std=[0.1, 0.1, 0.1]).start(env, np.random.default_rng(0), 10)

    class NoOptions(PointMassTask):
        def reset(self, *, seed: int | None = None, options: Any = None) -> Any:
            if options:
                raise ValueError("no reset options")
            return super().reset(seed=seed)

    with pytest.raises(TypeError, match="must accept options"):
        TargetExploration().start(NoOptions(axes=1), np.random.default_rng(0), 10)


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"exploration": "tt"}, ValueError, "Did you mean 't'"),
        ({"exploration": 3}, TypeError, "exploration must be"),
        ({"transitions_per_round": 0}, ValueError, "transitions_per_round"),
        ({"n_eval_episodes": -1}, ValueError, "n_eval_episodes"),
        ({"model_class": "LinearModle"}, ValueError, "Did you mean 'LinearModel'"),
        ({"model_class": dict}, TypeError, "DynamicsModel subclass"),
        ({"model_class": LinearModel(3, 1)}, ValueError, "state_dim=3"),
        ({"expert": lambda obs: obs}, ValueError, "own expert"),
        (
            {"exploration": "e", "exploration_kwargs": {"noise_std": 0.1}},
            ValueError,
            "no arguments",
        ),
        ({"exploration_kwargs": {"noise_std": -1.0}}, ValueError, "noise_std"),
        ({"model_kwargs": {"regularization": 0.0}}, ValueError, "regularization"),
    ],
)
def test_bad_arguments_raise_clearly(kwargs: dict, error: type, match: str) -> None:
    kwargs = {"model_class": "LinearModel", **kwargs}
    with pytest.raises(error, match=match):
        DAggerSysID(env=PointMassTask(axes=1), **kwargs)


def test_bad_env_and_data_raise_clearly() -> None:
    with pytest.raises(TypeError, match="target"):
        DAggerSysID("LinearModel", gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="needs t"):
        TimeVaryingLinearModel(2, 1, 5).update(np.zeros((1, 2)), np.zeros((1, 1)), np.zeros((1, 2)))
    with pytest.raises(ValueError, match=r"\[0, 4\]"):
        TimeVaryingLinearModel(2, 1, 5).predict(np.zeros(2), np.zeros(1), 7)
    with pytest.raises(ValueError, match="shape"):
        LinearModel(2, 1).update(np.zeros((3, 4)), np.zeros((3, 1)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="call learn"):
        DAggerSysID("LinearModel", PointMassTask(axes=1)).predict(np.zeros(2))
    with pytest.raises(ValueError, match="exploration_kwargs apply"):
        make_exploration(make_exploration("t"), noise_std=0.2)


# ---------------------------------------------------------------------- runs and the helicopter
def test_builds_and_runs_as_the_run_builder_does(tmp_path: Any) -> None:
    # dagger_gym.runs.make_run: the env prepared by id, then trainer(policy, venv, expert=...).
    from stable_baselines3.common.logger import configure

    from dagger_gym.trainers.imitation.training_env import prepare_training_env

    env_id = "SysIDTest/PointMass-v0"
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=PointMassTask, kwargs={"axes": 1})
    venv, expert = prepare_training_env(env_id, None, DAggerSysID.wrap_training_env, 1, {})
    trainer = DAggerSysID(
        "LinearModel",
        venv,
        expert=expert,
        seed=0,
        verbose=0,
        transitions_per_round=100,
        n_eval_episodes=2,
        checkpoint_dir=tmp_path,
    )
    trainer.set_logger(configure(str(tmp_path), ["csv"]))
    trainer.learn(200, progress_bar=False)
    trainer.save(tmp_path / "model.zip")
    trainer.save_dataset(tmp_path / "dataset.npz")
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    for column in ("eval/mean_reward", "eval/mean_cost", "sysid/transitions", "sysid/online_loss"):
        assert column in header


def test_helicopter_hover_smoke() -> None:
    helicopter = pytest.importorskip("dagger_gym.envs.helicopter")
    env = helicopter.HelicopterEnv(task="hover")
    trainer = DAggerSysID(
        "auto", env, exploration="en", transitions_per_round=1000, n_eval_episodes=3, seed=0
    )
    trainer.learn(2000)
    assert isinstance(trainer.model, LinearModel) and not trainer.model.time_varying
    assert [h["transitions"] for h in trainer.round_history] == [1000, 2000]
    assert trainer.best_cost <= 1.1 * trainer.evaluate_expert()["mean_cost"]
