"""DAgger and BC: labels, mixing, determinism, saving, resuming, SB3 compatibility."""

from __future__ import annotations

import csv

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import (
    BaseCallback,
    CheckpointCallback,
    EvalCallback,
    StopTrainingOnRewardThreshold,
)
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv
from support import RecordActions

from dagger_gym.experts import expert_for
from dagger_gym.trainers import BC, DAgger
from dagger_gym.wrappers import QueryExpert

FAST = {"n_eval_episodes": 2, "learner_kwargs": {"gradient_steps": 50}}


def _recorded_env(expert, seed=0):
    recorder = RecordActions(gym.make("CartPole-v1"))
    return recorder, DummyVecEnv([lambda: QueryExpert(recorder, expert)])


def test_subproc_labels_match_the_expert_across_episode_ends(cartpole_expert):
    env = make_vec_env(
        "CartPole-v1",
        n_envs=4,
        vec_env_cls=SubprocVecEnv,
        wrapper_class=QueryExpert,
        wrapper_kwargs={"expert": cartpole_expert},
    )
    try:
        # A random-ish policy with beta = 0.5 ends episodes often: many automatic resets.
        model = DAgger(
            "MlpPolicy",
            env,
            expert=cartpole_expert,
            steps_per_round=800,
            beta_schedule=0.5,
            seed=1,
            **FAST,
        )
        model.learn(800)
    finally:
        env.close()
    data = model.dataset
    assert len(data) == 800
    recomputed = expert_for("CartPole-v1").label_batch(data.observations)
    np.testing.assert_array_equal(data.actions, recomputed)
    first_steps = np.flatnonzero(data.steps == 0)
    assert len(first_steps) > 8, "the test must cross episode boundaries"
    # Every episode's first observation is a fresh reset state (|x_i| <= 0.05 in CartPole).
    assert np.all(np.abs(data.observations[first_steps]) <= 0.05)


@pytest.mark.parametrize("beta", [0.0, 1.0])
def test_beta_zero_and_one_decide_who_acts(cartpole_expert, beta):
    recorder, env = _recorded_env(cartpole_expert)
    model = DAgger(
        "MlpPolicy",
        env,
        expert=cartpole_expert,
        beta_schedule=beta,
        steps_per_round=300,
        seed=0,
        **FAST,
    )
    model.learn(300)
    executed = np.asarray(recorder.executed)
    first = model.dataset.round_indices(1)
    if beta == 1.0:
        np.testing.assert_array_equal(executed, model.dataset.actions[first])
        assert model.round_history[0]["expert_action_fraction"] == 1.0
    else:
        # Round 1 ran the untrained policy alone: its own deterministic actions, never the expert's.
        assert model.round_history[0]["expert_action_fraction"] == 0.0
        # The same seed builds the same untrained policy that acted in round 1.
        untrained = DAgger("MlpPolicy", "CartPole-v1", expert=cartpole_expert, seed=0, **FAST)
        learner_actions, _ = untrained.policy.predict(
            model.dataset.observations[first], deterministic=True
        )
        np.testing.assert_array_equal(executed, learner_actions)


def test_executed_fraction_matches_beta(cartpole_expert):
    model = DAgger(
        "MlpPolicy",
        "CartPole-v1",
        expert=cartpole_expert,
        beta_schedule=0.3,
        n_envs=2,
        steps_per_round=4000,
        seed=3,
        **FAST,
    )
    model.learn(4000)
    fraction = model.round_history[0]["expert_action_fraction"]
    assert abs(fraction - 0.3) < 0.03  # binomial std at n = 4000 is 0.007


def test_exponential_schedule_and_round_metrics_are_logged(tmp_path, cartpole_expert):
    model = DAgger(
        "MlpPolicy",
        "CartPole-v1",
        expert=cartpole_expert,
        beta_schedule="exponential:0.5",
        steps_per_round=200,
        seed=0,
        **FAST,
    )
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(600)
    with open(tmp_path / "progress.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [float(r["dagger/beta"]) for r in rows] == [1.0, 0.5, 0.25]
    for key in (
        "dagger/round",
        "dagger/expert_labels",
        "dagger/online_loss",
        "dagger/train_loss",
        "dagger/regret_estimate",
        "eval/mean_reward",
    ):
        assert rows[-1][key] != "", key
    assert [int(float(r["dagger/expert_labels"])) for r in rows] == [200, 400, 600]


def test_same_seed_same_dataset_and_parameters(cartpole_expert):
    def run():
        model = DAgger(
            "MlpPolicy",
            "CartPole-v1",
            expert=cartpole_expert,
            beta_schedule=0.5,
            steps_per_round=300,
            seed=7,
            **FAST,
        )
        return model.learn(600)

    a, b = run(), run()
    np.testing.assert_array_equal(a.dataset.observations, b.dataset.observations)
    np.testing.assert_array_equal(a.dataset.actions, b.dataset.actions)
    for (name, pa), (_, pb) in zip(
        a.policy.state_dict().items(), b.policy.state_dict().items(), strict=True
    ):
        assert torch.equal(pa, pb), name
    c = DAgger(
        "MlpPolicy",
        "CartPole-v1",
        expert=cartpole_expert,
        beta_schedule=0.5,
        steps_per_round=300,
        seed=8,
        **FAST,
    ).learn(600)
    assert not np.array_equal(a.dataset.observations, c.dataset.observations)


def test_save_load_predicts_identically_and_resumes(tmp_path, cartpole_expert):
    model = DAgger(
        "MlpPolicy",
        "CartPole-v1",
        expert=cartpole_expert,
        beta_schedule="exponential:0.5",
        steps_per_round=200,
        seed=0,
        **FAST,
    )
    model.learn(400)
    model.save(tmp_path / "model")
    model.save_dataset(tmp_path / "dataset")
    loaded = DAgger.load(
        tmp_path / "model",
        env=make_vec_env(
            "CartPole-v1", wrapper_class=QueryExpert, wrapper_kwargs={"expert": cartpole_expert}
        ),
        expert=cartpole_expert,
    )
    obs = np.stack([gym.make("CartPole-v1").observation_space.sample() for _ in range(64)])
    np.testing.assert_array_equal(
        model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    )
    loaded.load_dataset(tmp_path / "dataset.npz")
    assert len(loaded.dataset) == 400
    loaded.learn(200, reset_num_timesteps=False)
    assert loaded.num_timesteps == 600
    assert [r["round"] for r in loaded.round_history][-1] == 3
    assert loaded.round_history[-1]["beta"] == 0.25  # the schedule continued at round 3
    assert loaded.dataset.n_rounds == 3 and len(loaded.dataset) == 600
    params = model.get_parameters()
    fresh = DAgger("MlpPolicy", "CartPole-v1", expert=cartpole_expert, seed=5, **FAST)
    fresh.set_parameters(params)
    np.testing.assert_array_equal(
        model.predict(obs, deterministic=True)[0], fresh.predict(obs, deterministic=True)[0]
    )


class _Crash(BaseCallback):
    def __init__(self, at_step: int) -> None:
        super().__init__()
        self.at_step = at_step

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.at_step:
            raise KeyboardInterrupt("killed")
        return True


def test_a_run_killed_mid_round_resumes_from_the_last_complete_round(tmp_path, cartpole_expert):
    model = DAgger(
        "MlpPolicy",
        "CartPole-v1",
        expert=cartpole_expert,
        steps_per_round=200,
        checkpoint_dir=tmp_path,
        seed=0,
        **FAST,
    )
    with pytest.raises(KeyboardInterrupt):
        model.learn(1000, callback=_Crash(at_step=500))  # dies in round 3
    resumed = DAgger.resume(tmp_path, env=gym.make("CartPole-v1"), expert=cartpole_expert)
    assert resumed._round == 2
    assert resumed.dataset.n_rounds == 2 and len(resumed.dataset) == 400
    resumed.learn(400, reset_num_timesteps=False)
    assert [r["round"] for r in resumed.round_history] == [1, 2, 3, 4]
    assert len(resumed.dataset) == 800


def test_sb3_callbacks_run_inside_learn(tmp_path, cartpole_expert):
    eval_env = make_vec_env("CartPole-v1")
    stop = StopTrainingOnRewardThreshold(reward_threshold=-1.0)  # any return beats it: stop at once
    eval_callback = EvalCallback(
        eval_env,
        eval_freq=150,
        n_eval_episodes=2,
        callback_on_new_best=stop,
        log_path=str(tmp_path),
    )
    checkpoint = CheckpointCallback(
        save_freq=100, save_path=str(tmp_path / "ckpt"), name_prefix="dagger"
    )
    model = DAgger(
        "MlpPolicy", "CartPole-v1", expert=cartpole_expert, steps_per_round=200, seed=0, **FAST
    )
    model.learn(1000, callback=[checkpoint, eval_callback])
    assert eval_callback.n_calls == 150 and (tmp_path / "evaluations.npz").exists()
    assert model.num_timesteps == 150  # stopped by StopTrainingOnRewardThreshold
    saved = sorted((tmp_path / "ckpt").glob("dagger_*_steps.zip"))
    assert [p.name for p in saved] == ["dagger_100_steps.zip"]
    assert DAgger.load(saved[0]).predict(np.zeros(4, dtype=np.float32))[0] in (0, 1)


def test_a_callback_returning_false_stops_training(cartpole_expert):
    class StopAt(BaseCallback):
        def _on_step(self) -> bool:
            return self.n_calls < 30

    model = DAgger(
        "MlpPolicy", "CartPole-v1", expert=cartpole_expert, steps_per_round=200, seed=0, **FAST
    )
    assert model.learn(1000, callback=StopAt()) is model
    assert model.num_timesteps == 30 and len(model.dataset) == 30


def test_progress_bar_and_evaluate_policy(cartpole_expert, capsys):
    model = DAgger(
        "MlpPolicy", "CartPole-v1", expert=cartpole_expert, steps_per_round=100, seed=0, **FAST
    )
    model.learn(200, progress_bar=True)
    assert "200/200" in capsys.readouterr().out
    env = gym.make("CartPole-v1")
    env.reset(seed=7)
    mean, _ = evaluate_policy(model, env, n_eval_episodes=5, warn=False)
    # Every CartPole episode scores at least 1; a random policy averages about 20, a constant
    # action about 9, and 200 labels already take this model near 100.
    assert mean > 50, mean


def test_main_process_labelling_for_unwrapped_vec_envs(cartpole_expert):
    env = make_vec_env("CartPole-v1", n_envs=2)  # no QueryExpert: labels computed in the trainer
    model = DAgger(
        "MlpPolicy",
        env,
        expert=cartpole_expert,
        beta_schedule=0.5,
        steps_per_round=300,
        seed=0,
        **FAST,
    )
    model.learn(300)
    np.testing.assert_array_equal(
        model.dataset.actions, cartpole_expert.label_batch(model.dataset.observations)
    )


def test_bc_fits_from_a_given_dataset(cartpole_expert):
    collector = BC(
        "MlpPolicy", "CartPole-v1", expert=cartpole_expert, steps_per_round=1000, seed=0, **FAST
    )
    collector.learn(1000)
    student = BC(
        "MlpPolicy",
        "CartPole-v1",
        expert=cartpole_expert,
        seed=1,
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 500},
    )
    student.fit(collector.dataset, n_updates=4)
    agreement = np.mean(
        student.predict(collector.dataset.observations, deterministic=True)[0]
        == collector.dataset.actions
    )
    assert agreement > 0.9
    assert student.num_timesteps == 0 and student._round == 4
