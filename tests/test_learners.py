"""The online learners: which data each one fits, and that the trainer works with any of them."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dagger_gym.learners import FTRL, LEARNERS, FollowTheLeader, OnlineGradientDescent, WarmStartFTL
from dagger_gym.trainers import DAgger, make_beta_schedule


class _Spy:
    """Records the pool of dataset indices each round's gradient steps draw from."""

    def __init__(self, learner):
        self.pools: list[np.ndarray] = []
        original = learner._gradient_steps

        def gradient_steps(dataset, pool, *args, **kwargs):
            self.pools.append(np.asarray(pool).copy())
            return original(dataset, pool, *args, **kwargs)

        learner._gradient_steps = gradient_steps


def _dagger(learner, **kwargs):
    return DAgger(
        "MlpPolicy",
        "CartPole-v1",
        learner=learner,
        rollout_steps=200,
        n_eval_episodes=0,
        seed=0,
        **kwargs,
    )


@pytest.mark.parametrize("name", ["warm_ftl", "ftl", "ftrl", "ogd"])
def test_every_gradient_learner_drives_the_same_trainer(name):
    kwargs = {"n_epochs": 2} if name == "ftl" else {"gradient_steps": 100}
    model = _dagger(name, learner_kwargs=kwargs).learn(600)
    losses = [row["train_loss"] for row in model.round_history]
    assert type(model.learner) is LEARNERS[name]
    assert all(np.isfinite(losses)) and losses[-1] < 0.69  # below chance (log 2)


def test_ogd_fits_only_the_new_round_and_warm_ftl_all_of_d():
    ogd, warm = OnlineGradientDescent(gradient_steps=20), WarmStartFTL(gradient_steps=200)
    for learner in (ogd, warm):
        model = _dagger(learner)
        spy = _Spy(model.learner)
        model.learn(600)
        last_pool = spy.pools[-1]
        if learner is ogd:
            np.testing.assert_array_equal(last_pool, np.arange(400, 600))  # round 3 only
        else:
            np.testing.assert_array_equal(last_pool, np.arange(600))  # all of D


def test_ftl_refits_from_fresh_weights():
    model = _dagger(FollowTheLeader(n_epochs=1))
    model.learn(200)
    trained = [p.detach().clone() for p in model.policy.parameters()]
    model.learner._reinitialise()
    fresh = list(model.policy.parameters())
    assert any(not torch.equal(a, b) for a, b in zip(trained, fresh, strict=True))


def test_ftrl_pulls_toward_the_initial_weights():
    def distance(reg):
        model = _dagger(FTRL(reg=reg, gradient_steps=200))
        start = [p.detach().clone() for p in model.policy.parameters()]
        model.learn(400)
        return sum(
            float((p - s).pow(2).sum())
            for p, s in zip(model.policy.parameters(), start, strict=True)
        )

    assert distance(10.0) < distance(0.0)


def test_beta_schedules():
    assert [make_beta_schedule("indicator")(i) for i in (1, 2, 3)] == [1.0, 0.0, 0.0]
    assert [make_beta_schedule("exponential:0.5")(i) for i in (1, 2, 3)] == [1.0, 0.5, 0.25]
    assert [make_beta_schedule("linear:4")(i) for i in (1, 3, 5, 9)] == [1.0, 0.5, 0.0, 0.0]
    assert make_beta_schedule(lambda i: 1 / i)(4) == 0.25
    with pytest.raises(ValueError, match=r"returned 2.0 for round 1"):
        make_beta_schedule(lambda i: 2.0)(1)
    with pytest.raises(ValueError, match="Unknown learner 'wam_ftl'. Did you mean 'warm_ftl'"):
        _dagger("wam_ftl")
