"""Arguments checked before any data is collected, sensible defaults, online stability."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.evaluation import evaluate_policy

from dagger_gym.learners.online import WarmStartFTL
from dagger_gym.trainers import SEARN, AggreVaTe, DAgger, ForwardTraining

FAST = {"n_eval_episodes": 0, "seed": 0}


def test_n_envs_is_checked():
    with pytest.raises(ValueError, match="n_envs must be at least 1"):
        DAgger("MlpPolicy", "CartPole-v1", n_envs=0)
    with pytest.raises(TypeError, match="n_envs must be an integer"):
        DAgger("MlpPolicy", "CartPole-v1", n_envs=2.5)
    with pytest.raises(ValueError, match="applies when env is an id"):
        DAgger("MlpPolicy", gym.make("CartPole-v1"), n_envs=4)


def test_all_eval_episodes_needs_an_episode_list():
    with pytest.raises(ValueError, match=r"CartPole-v1 has none.*n_eval_episodes=10"):
        DAgger("MlpPolicy", "CartPole-v1", n_eval_episodes="all")
    with pytest.raises(ValueError, match="n_eval_episodes must be"):
        DAgger("MlpPolicy", "CartPole-v1", n_eval_episodes=-1)


def test_checkpoint_dir_that_is_a_file_is_refused(tmp_path):
    path = tmp_path / "a_file"
    path.write_text("x")
    with pytest.raises(ValueError, match="is a file, not a folder"):
        DAgger("MlpPolicy", "CartPole-v1", checkpoint_dir=path)


@pytest.mark.parametrize(
    ("schedule", "message"),
    [
        ("exponential:abc", "not a number: write e.g. 'exponential:0.5'"),
        ("linear:x", "not a number"),
        ("indicator:3", "takes no parameter"),
        ("exponentail", "Did you mean 'exponential'"),
    ],
)
def test_malformed_schedules_are_refused_at_construction(schedule, message):
    with pytest.raises(ValueError, match=message):
        DAgger("MlpPolicy", "CartPole-v1", beta_schedule=schedule)


def test_a_mistyped_argument_names_the_closest():
    with pytest.raises(TypeError, match="Did you mean 'steps_per_round'"):
        DAgger("MlpPolicy", "CartPole-v1", steps_per_rond=100)


def test_old_argument_names_still_work_with_a_warning():
    with pytest.warns(DeprecationWarning, match="now called 'steps_per_round'"):
        model = DAgger("MlpPolicy", "CartPole-v1", rollout_steps=123)
    assert model.steps_per_round == 123


def test_total_timesteps_is_checked():
    model = DAgger("MlpPolicy", "CartPole-v1", **FAST)
    with pytest.raises(ValueError, match="at least 1"):
        model.learn(0)
    with pytest.raises(TypeError, match="integer"):
        model.learn(100.5)
    assert len(model.dataset) == 0
    model.learn(1e2)  # a whole float, as SB3 users write learn(1e5)
    assert len(model.dataset) == 100


@pytest.mark.parametrize("n_envs", [1, 3, 4])
def test_learn_collects_exactly_n_labels_with_several_envs(n_envs):
    model = DAgger(
        "MlpPolicy",
        "CartPole-v1",
        n_envs=n_envs,
        steps_per_round=250,
        learner_kwargs={"gradient_steps": 5},
        **FAST,
    )
    model.learn(1000)
    assert len(model.dataset) == 1000 and model.num_timesteps == 1000
    assert [int(np.sum(model.dataset.rounds == r)) for r in (1, 2, 3, 4)] == [250] * 4


def test_forward_training_chooses_its_blocks_from_the_budget():
    model = ForwardTraining("MlpPolicy", "CartPole-v1", steps_per_round=1000, **FAST)
    model.learn(6000)
    # 1,000 labels per round: 3 blocks cost 1,000 x (1 + 2 + 3) = 6,000 steps at most.
    assert model.steps_per_policy == 167 and model.n_policies == 3 and model._round == 3
    mean, _ = evaluate_policy(model, gym.make("CartPole-v1"), n_eval_episodes=5)
    assert mean >= 450  # every time step has a trained policy


def test_forward_training_warns_when_the_budget_leaves_blocks_untrained():
    model = ForwardTraining(
        "MlpPolicy", "CartPole-v1", steps_per_policy=1, steps_per_round=100, **FAST
    )
    with pytest.warns(UserWarning, match=r"500 blocks of 1 steps.*100 x 500 x 501 / 2"):
        model.learn(200)


def test_searn_defaults_keep_a_round_cheap_and_say_what_it_costs(capsys):
    model = SEARN("MlpPolicy", "CartPole-v1", verbose=1, steps_per_round=200, **FAST)
    assert model.rollout_horizon == 20
    assert model.rollout_fraction == pytest.approx(4 / (2 * 21))
    model.learn(200)
    out = capsys.readouterr().out
    assert "about 800 simulated steps for 200 collected steps" in out
    estimator = model._cost_to_go
    assert estimator is not None and estimator.simulated_steps <= 4 * 200 * 2


def test_expensive_rollouts_warn_with_the_arithmetic():
    model = AggreVaTe("MlpPolicy", "CartPole-v1", sample_probability=0.5, **FAST)
    with pytest.warns(UserWarning, match=r"0.5 of the visited states x 2 actions x up to 500"):
        model.learn(10)


# ---------------------------------------------------------------- online stability (§4.4)
class _Unstable(WarmStartFTL):
    """Warm-started FTL that jumps to random weights before each update (unstable on purpose)."""

    def update(self, dataset, new_indices, round_number):
        with torch.no_grad():
            for parameter in self._policy().parameters():
                parameter.add_(torch.randn_like(parameter) * 3.0)
        return super().update(dataset, new_indices, round_number)


def _stability(learner, learner_kwargs):
    model = DAgger(
        "LinearPolicy",
        "CartPole-v1",
        steps_per_round=200,
        learner=learner,
        learner_kwargs=learner_kwargs,
        policy_kwargs={"loss": "logistic", "l2": 1e-2},
        **FAST,
    )
    model.learn(1600)
    return [h["online_stability"] for h in model.round_history]


def test_online_stability_shrinks_with_ftl_on_a_convex_problem():
    stability = _stability("convex_ftl", {})
    assert len(stability) == 8
    assert np.mean(stability[-3:]) < 0.5 * np.mean(stability[:3])


def test_online_stability_does_not_shrink_with_an_unstable_learner():
    stability = _stability(_Unstable(gradient_steps=20), None)
    assert np.mean(stability[-3:]) > 0.5 * np.mean(stability[:3])
    assert min(stability) > 0.1


def test_a_round_can_end_with_the_episode():
    model = DAgger(
        "MlpPolicy",
        "CartPole-v1",
        round_ends="episode",
        steps_per_round=300,
        learner_kwargs={"gradient_steps": 5},
        **FAST,
    )
    model.learn(2000)
    data = model.dataset
    sizes = [int(np.sum(data.rounds == r)) for r in np.unique(data.rounds)]
    for round_number in np.unique(data.rounds)[:-1]:
        last = np.flatnonzero(data.rounds == round_number)[-1]
        # a round ends with its episode (the next round starts one) or at the 300-step cap
        assert data.steps[last + 1] == 0 or sizes[round_number - 1] == 300
    assert min(sizes) < 300 and max(sizes) == 300
    with pytest.raises(ValueError, match="Did you mean 'episode'"):
        DAgger("MlpPolicy", "CartPole-v1", round_ends="episodes")
