"""``learner="hedge"`` from the trainers: DAgger over fixed policies (reference §3.1)."""

from __future__ import annotations

import numpy as np
import pytest

from dagger_gym.policies import MixturePolicy
from dagger_gym.trainers import BC, SEARN, DAgger, ForwardTraining, SMILe

FAST = {"n_eval_episodes": 0, "seed": 0, "steps_per_round": 200}


@pytest.fixture(scope="module")
def candidates():
    good = BC("MlpPolicy", "CartPole-v1", learner_kwargs={"gradient_steps": 300}, **FAST)
    good.learn(1000)
    untrained = BC("MlpPolicy", "CartPole-v1", **{**FAST, "seed": 1})
    return [untrained, good]


def test_dagger_with_hedge_puts_the_weight_on_the_better_policy(candidates, tmp_path):
    model = DAgger(
        "MlpPolicy",
        "CartPole-v1",
        learner="hedge",
        learner_kwargs={"candidates": candidates, "eta": 2.0},
        **FAST,
    )
    assert isinstance(model.policy, MixturePolicy) and model.policy.n_components == 2
    model.learn(1000)
    weights = model.policy.weights
    assert weights[1] > 0.95, weights
    assert model.round_history[-1]["hedge_weight_max"] == pytest.approx(weights.max())
    model.save(tmp_path / "hedge")
    loaded = DAgger.load(tmp_path / "hedge", env="CartPole-v1")
    np.testing.assert_allclose(loaded.policy.weights, weights)
    obs = np.random.default_rng(0).normal(size=(16, 4)).astype(np.float32)
    good = candidates[1].policy
    np.testing.assert_array_equal(
        loaded.policy.components[1].predict(obs, deterministic=True)[0],
        good.predict(obs, deterministic=True)[0],
    )
    loaded.learn(200)  # a loaded Hedge reweighs the rebuilt components


def test_hedge_without_candidates_says_how_to_give_them():
    with pytest.raises(ValueError, match=r"learner_kwargs=\{'candidates'"):
        DAgger("MlpPolicy", "CartPole-v1", learner="hedge", **FAST)


@pytest.mark.parametrize("cls", [SMILe, SEARN, ForwardTraining], ids=lambda c: c.__name__)
def test_trainers_that_fit_new_policies_refuse_hedge(cls):
    with pytest.raises(ValueError, match=r"Hedge fits none.*DAgger\(\.\.\., learner='hedge'"):
        cls("MlpPolicy", "CartPole-v1", learner="hedge", **FAST)
