"""What a new user gets wrong with the trainers: one clear line, at construction, nothing lost.

Each test is a case that was silent, late or cryptic before (a warm start dropping its data, a
typo found only at ``learn``, an SB3 or numpy error from deep inside); the messages name the
problem and the fix.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

from dagger_gym.trainers import AggreVaTe, DAgger, ForwardTraining, HGDAgger, SMILe
from dagger_gym.trainers.sysid import DAggerSysID, OptimisticSysID


@pytest.fixture(scope="module")
def cartpole_data(tmp_path_factory: pytest.TempPathFactory) -> str:
    """A dataset file of two DAgger rounds on CartPole (200 rows)."""
    model = DAgger(
        "MlpPolicy",
        "CartPole-v1",
        steps_per_round=100,
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 50},
        seed=0,
    )
    model.learn(200)
    return str(model.save_dataset(tmp_path_factory.mktemp("data") / "dataset.npz"))


def test_a_new_dagger_keeps_a_loaded_dataset_and_trains_on_it(cartpole_data: str) -> None:
    model = DAgger(
        "MlpPolicy", "CartPole-v1", steps_per_round=50, n_eval_episodes=0, learner="ftl", seed=1
    )
    loaded = model.load_dataset(cartpole_data)
    assert len(loaded) == 200 and set(loaded.rounds.tolist()) == {0}
    model.learn(50)
    assert np.bincount(model.dataset.rounds).tolist() == [200, 50]
    # FTL refits on all of D: the policy imitates the loaded labels too.
    actions, _ = model.predict(model.dataset.observations[:200], deterministic=True)
    assert np.mean(actions == model.dataset.actions[:200]) > 0.8


def test_a_warm_started_run_resumes_with_its_loaded_rows(cartpole_data: str, tmp_path) -> None:
    folder = tmp_path / "run"
    model = DAgger(
        "MlpPolicy", "CartPole-v1", steps_per_round=50, n_eval_episodes=0, checkpoint_dir=folder
    )
    model.load_dataset(cartpole_data)
    model.learn(100)
    resumed = DAgger.resume(folder, "CartPole-v1")
    assert np.bincount(resumed.dataset.rounds).tolist() == [200, 50, 50]


@pytest.mark.parametrize(
    ("make", "reason"),
    [
        (lambda: SMILe("MlpPolicy", "CartPole-v1"), "trains on each new round's data alone"),
        (lambda: DAgger("MlpPolicy", "CartPole-v1", learner="ogd"), "new round's data alone"),
        (lambda: ForwardTraining("MlpPolicy", "CartPole-v1"), "has no block to train"),
    ],
)
def test_a_warm_start_the_updates_would_ignore_is_refused(cartpole_data, make, reason) -> None:
    model = make()
    with pytest.raises(ValueError, match=f"would never use the 200 samples.*{reason}"):
        model.load_dataset(cartpole_data)
    assert len(model.dataset) == 0


def test_a_new_sysid_trainer_learns_from_a_loaded_dataset(tmp_path) -> None:
    first = DAggerSysID("LinearModel", "DaggerGym/HelicopterHover-v0", seed=0)
    first.learn(2000)
    path = first.save_dataset(tmp_path / "transitions.npz")
    second = DAggerSysID("LinearModel", "DaggerGym/HelicopterHover-v0", seed=1)
    second.load_dataset(path)
    assert len(second.dataset) == 2000 and set(second.dataset.rounds.tolist()) == {0}
    data = first.dataset
    error = second.model.prediction_error(data.states, data.controls, data.next_states)
    assert error == pytest.approx(
        first.model.prediction_error(data.states, data.controls, data.next_states), rel=1e-6
    )


def test_a_new_optimistic_trainer_counts_a_loaded_dataset(tmp_path) -> None:
    first = OptimisticSysID("DaggerGym/RiverSwim-v0", seed=0)
    first.learn(500)
    path = first.save_dataset(tmp_path / "transitions.npz")
    second = OptimisticSysID("DaggerGym/RiverSwim-v0", seed=1)
    second.load_dataset(path)
    assert second.counts.sum() == 500
    np.testing.assert_array_equal(second.counts, first.counts)


def test_a_missing_model_file_is_named_as_written() -> None:
    with pytest.raises(FileNotFoundError, match=r"^No model file nope\.zip: check the path") as e:
        DAgger.load("nope.zip")
    assert "zip.zip" not in str(e.value)
    with pytest.raises(FileNotFoundError, match=r"No model file nope \(nor nope\.zip\)"):
        DAgger.load("nope")


def test_a_run_folder_given_to_load_points_to_resume(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="is a folder, not a model file.*resume"):
        DAgger.load(tmp_path)


@pytest.mark.parametrize(("name", "close"), [("MLPPolicy", "MlpPolicy"), ("mlp", "MlpPolicy")])
def test_a_mistyped_policy_name_gets_the_close_one(name: str, close: str) -> None:
    with pytest.raises(ValueError, match=f"Unknown policy '{name}'.*Did you mean '{close}'"):
        DAgger(name, "CartPole-v1")


def test_a_mistyped_learner_keyword_is_named_at_construction() -> None:
    with pytest.raises(TypeError, match="learner_kwargs.*'gradient_step'.*'gradient_steps'"):
        DAgger("MlpPolicy", "CartPole-v1", learner_kwargs={"gradient_step": 5})


def test_a_mistyped_model_keyword_is_named_at_construction() -> None:
    with pytest.raises(TypeError, match="model_kwargs.*'regularisation'.*'regularization'"):
        DAggerSysID(
            "LinearModel", "DaggerGym/HelicopterHover-v0", model_kwargs={"regularisation": 1}
        )


def test_expert_env_on_an_env_without_its_own_expert_is_refused_at_construction() -> None:
    with pytest.raises(ValueError, match=r"expert='env'.*CartPoleEnv\) has none.*Leave expert="):
        DAgger("MlpPolicy", "CartPole-v1", expert="env")
    with pytest.raises(ValueError, match="has none"):
        DAgger("MlpPolicy", gym.make("CartPole-v1"), expert="env")


def test_an_expert_gate_without_an_intervening_expert_is_refused_at_construction() -> None:
    with pytest.raises(ValueError, match="gate='expert' needs an expert that says when"):
        HGDAgger("MlpPolicy", "CartPole-v1", gate="expert")


class _TextEnv(gym.Env):
    observation_space = gym.spaces.Text(8)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return "ab", {}

    def step(self, action):
        return "ab", 0.0, False, False, {}


def test_observations_sb3_cannot_take_are_named() -> None:
    with pytest.raises(TypeError, match="_TextEnv has Text observations.*ObservationWrapper"):
        DAgger("MlpPolicy", _TextEnv(), expert=lambda obs: np.zeros(len(obs), dtype=int))


def test_resuming_with_a_callable_expert_and_no_env_says_pass_env(tmp_path) -> None:
    folder = tmp_path / "run"
    DAgger(
        "MlpPolicy", "CartPole-v1", steps_per_round=50, n_eval_episodes=0, checkpoint_dir=folder
    ).learn(50)
    with pytest.raises(ValueError, match=r"no env was given: pass env= as well.*resume\(folder"):
        DAgger.resume(folder, expert=lambda obs: np.zeros(len(obs), dtype=int))


def test_a_sysid_controller_names_the_state_size_it_takes() -> None:
    model = DAggerSysID("LinearModel", "DaggerGym/HelicopterHover-v0", seed=0)
    model.learn(1000)
    n = model.observation_space.shape[0]
    with pytest.raises(ValueError, match=rf"states of {n} values.*got an array of shape \(5, 16\)"):
        model.predict(np.zeros((5, 16)))
    assert model.predict(np.zeros((5, n)))[0].shape[0] == 5


def test_sysid_on_a_task_that_is_not_a_control_task_says_so() -> None:
    from dagger_gym.experts import expert_for

    with pytest.raises(TypeError, match="CartPoleEnv is not a control task.*HelicopterHover"):
        DAggerSysID("LinearModel", "CartPole-v1", expert=expert_for("CartPole-v1"))


def test_forward_training_past_its_last_block_warns_that_nothing_is_collected() -> None:
    model = ForwardTraining(
        "MlpPolicy", "CartPole-v1", steps_per_round=20, steps_per_policy=250, n_eval_episodes=0
    )
    model.learn(60)
    assert model._finished()
    before = model.num_timesteps
    with pytest.warns(UserWarning, match="trained all its 2 policies.*collects nothing more"):
        model.learn(60, reset_num_timesteps=False)
    assert model.num_timesteps == before


def test_num_workers_with_the_local_collector_is_refused() -> None:
    with pytest.raises(ValueError, match="num_workers apply to collector='ray'.*collects locally"):
        DAgger("MlpPolicy", "CartPole-v1", num_workers=4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        DAgger("MlpPolicy", "CartPole-v1", n_envs=2)  # the local envs: no warning, no error


_POSITION = [0.0]  # the state of _GlobalEnv lives here, outside the env: clones cannot copy it


class _GlobalEnv(gym.Env):
    observation_space = gym.spaces.Box(-100, 100, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        _POSITION[0] = 0.0
        return np.array(_POSITION, np.float32), {}

    def step(self, action):
        _POSITION[0] += 1.0 if action == 1 else -1.0
        return np.array(_POSITION, np.float32), -abs(_POSITION[0]), False, False, {}

    def expert_action(self) -> int:
        return 0 if _POSITION[0] > 0 else 1


def test_rollouts_from_clones_that_do_not_replay_are_refused() -> None:
    gym.register("MisuseGlobal-v0", entry_point=_GlobalEnv, max_episode_steps=10)
    model = AggreVaTe(
        "MlpPolicy",
        "MisuseGlobal-v0",
        expert="env",
        steps_per_round=20,
        rollout_horizon=5,
        n_eval_episodes=0,
    )
    with pytest.raises(ValueError, match="does not replay from a restored state.*module global"):
        model.learn(40)  # checked at the start, whichever states the rollouts would draw
    assert len(model.dataset) == 0 and model.num_timesteps == 0
