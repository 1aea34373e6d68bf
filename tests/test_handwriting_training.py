"""The handwriting task through the trainers and the CLI: held-out folds, character accuracy."""

from __future__ import annotations

import csv

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from support import run_cli

from dagger_gym.experts import EnvExpert, expert_for
from dagger_gym.learners import ConvexFTL
from dagger_gym.policies import LinearPolicy
from dagger_gym.trainers import BC, DAgger

TRAIN = {"synthetic": True, "history": 1, "folds": [0, 1, 2, 3, 4, 5, 6, 7, 8]}
TEST = {"synthetic": True, "history": 1, "folds": [9], "word_order": "sequential"}


def _char_accuracy(policy, env_kwargs) -> float:
    """Character accuracy over every test word, computed step by step."""
    env = gym.make("DaggerGym/Handwriting-v0", **env_kwargs)
    correct = total = 0
    obs, _ = env.reset(seed=0)
    for _ in range(env.unwrapped.n_words):
        done = False
        while not done:
            action, _ = policy.predict(obs, deterministic=True)
            obs, reward, done, _, _ = env.step(int(action))
            correct, total = correct + reward, total + 1
        obs, _ = env.reset()
    return correct / total


def test_dagger_reports_character_accuracy_on_the_held_out_fold():
    expert = expert_for("DaggerGym/Handwriting-v0", synthetic=True)
    assert isinstance(expert, EnvExpert)
    env = make_vec_env(
        "DaggerGym/Handwriting-v0",
        n_envs=2,
        env_kwargs=TRAIN,
        wrapper_class=DAgger.wrap_training_env,
        wrapper_kwargs={"expert": expert},
    )
    model = DAgger(
        LinearPolicy,
        env,
        expert=expert,
        policy_kwargs={"loss": "hinge"},
        learner=ConvexFTL(max_iter=50),
        steps_per_round=600,
        n_eval_episodes="all",
        eval_env_kwargs=TEST,
        return_best=False,
        seed=0,
    )
    model.learn(1200)
    accuracies = [row["eval_char_accuracy"] for row in model.round_history]
    assert len(accuracies) == 2 and all(0.0 <= a <= 1.0 for a in accuracies)
    # The logged figure is the character accuracy over every test word, once each.
    assert accuracies[-1] == np.float64(_char_accuracy(model.policy, TEST))
    # Weighted by word length, it is the total reward over the total characters.
    last = model.round_history[-1]
    assert np.isclose(last["eval_mean_reward"] / last["eval_mean_ep_length"], accuracies[-1])


def test_dagger_trains_on_its_own_mistakes_and_supervised_on_true_letters():
    expert = expert_for("DaggerGym/Handwriting-v0", synthetic=True)
    kwargs = dict(policy_kwargs={"loss": "hinge"}, steps_per_round=400, n_eval_episodes=0, seed=0)
    bc = BC(
        LinearPolicy, gym.make("DaggerGym/Handwriting-v0", **TRAIN), expert=expert, **kwargs
    ).learn(800)
    dagger = DAgger(
        LinearPolicy, gym.make("DaggerGym/Handwriting-v0", **TRAIN), expert=expert, **kwargs
    ).learn(800)

    def previous_letters_wrong(model) -> float:
        data = model.dataset
        obs = data.observations
        later = data.steps > 0
        history = obs[later, 128:].argmax(axis=1)  # the previous predicted letter
        previous_labels = data.actions[np.flatnonzero(later) - 1]
        return float(np.mean(history != previous_labels))

    # Supervised learning only sees the true previous letter; DAgger's round 2 sees its errors.
    assert previous_letters_wrong(bc) == 0.0
    assert previous_letters_wrong(dagger) > 0.0


def test_cli_trains_handwriting_and_logs_character_accuracy(tmp_path):
    result = run_cli(
        "train",
        "--algo",
        "dagger",
        "--env",
        "DaggerGym/Handwriting-v0",
        "--n-timesteps",
        "800",
        "--log-folder",
        str(tmp_path),
        "--hyperparams",
        "steps_per_round=400",
        "env_kwargs={synthetic: true, history: 1, folds: [0, 1, 2, 3, 4, 5, 6, 7, 8]}",
        "eval_env_kwargs={synthetic: true, history: 1, folds: [9], word_order: sequential}",
    )
    assert result.returncode == 0, result.stderr
    run = tmp_path / "dagger" / "DaggerGym-Handwriting-v0_1"
    with open(run / "progress.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    # chance is 1/26; two rounds of the linear learner reach 0.74 and 0.86 on the synthetic words
    assert len(rows) == 2 and all(0.5 < float(r["eval/char_accuracy"]) <= 1 for r in rows)
    assert (run / "learning_curve.png").exists()


def test_cli_variants_name_the_known_ones(tmp_path):
    result = run_cli(
        "train",
        "--algo",
        "searn",
        "--env",
        "DaggerGym/Handwriting-v0",
        "--variant",
        "alpha0.5",
        "--log-folder",
        str(tmp_path),
    )
    assert result.returncode != 0 and "alpha0.8" in result.stderr and "alpha1" in result.stderr
