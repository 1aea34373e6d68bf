"""The online learners: which data each one fits, and that the trainer works with any of them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

from dagger_gym.data import AggregatedDataset
from dagger_gym.learners import (
    FTRL,
    LEARNERS,
    ConvexFTL,
    FollowTheLeader,
    OnlineGradientDescent,
    WarmStartFTL,
    batch_to_torch,
    imitation_losses,
)
from dagger_gym.learners.batches import DatasetTensors
from dagger_gym.policies import LinearPolicy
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


# ---------------------------------------------------------------------- batches, losses, speed
CARTPOLE = gym.make("CartPole-v1")


def _cartpole_data(n: int = 300, seed: int = 0) -> AggregatedDataset:
    rng = np.random.default_rng(seed)
    obs = rng.normal(scale=0.5, size=(n, 4)).astype(np.float32)
    dataset = AggregatedDataset(CARTPOLE.observation_space, CARTPOLE.action_space)
    dataset.extend(
        obs,
        (obs[:, 2] > 0).astype(np.int64),
        round_number=1,
        episodes=np.zeros(n),
        steps=np.arange(n),
        weights=rng.uniform(0.2, 2.0, size=n).astype(np.float32),
    )
    return dataset


def _mlp_policy(seed: int = 0) -> ActorCriticPolicy:
    torch.manual_seed(seed)
    return ActorCriticPolicy(CARTPOLE.observation_space, CARTPOLE.action_space, lambda _: 1e-3)


def test_cached_batches_equal_the_numpy_ones_and_follow_the_dataset():
    dataset, tensors = _cartpole_data(), DatasetTensors()
    indices = np.array([5, 0, 299, 5])
    expected = batch_to_torch(dataset.get(indices), torch.device("cpu"))
    batch = tensors.batch(dataset, indices, torch.device("cpu"))
    assert batch.keys() == {*expected.keys(), "rows"}
    assert batch["rows"].tolist() == indices.tolist()  # which rows (bootstrap weights are per row)
    for key, value in expected.items():
        assert batch[key].dtype == value.dtype and torch.equal(batch[key], value), key
    dataset.weights[5] = 7.0  # an edit in place is seen without a rebuild
    assert tensors.batch(dataset, indices, torch.device("cpu"))["weights"][0] == 7.0
    dataset.extend(  # a grown dataset (its columns may move) is seen too
        np.ones((2000, 4), np.float32),
        np.ones(2000, np.int64),
        round_number=2,
        episodes=np.ones(2000),
        steps=np.arange(2000),
    )
    grown = tensors.batch(dataset, np.array([2299, 5]), torch.device("cpu"))
    assert torch.equal(grown["obs"][0], torch.ones(4)) and grown["weights"][1] == 7.0


def test_the_fast_cross_entropy_is_the_categorical_negative_log_likelihood():
    policy, dataset = _mlp_policy(), _cartpole_data()
    batch = batch_to_torch(dataset.get(np.arange(64)), torch.device("cpu"))
    fast = imitation_losses(policy, batch)
    reference = -policy.get_distribution(batch["obs"]).log_prob(batch["actions"])
    torch.testing.assert_close(fast, reference, atol=1e-6, rtol=1e-6)
    grads = []
    for losses in (imitation_losses(policy, batch), reference):
        policy.zero_grad(set_to_none=True)
        losses.mean().backward(retain_graph=True)
        grads.append([p.grad.clone() for p in policy.parameters() if p.grad is not None])
    for fast_grad, reference_grad in zip(*grads, strict=True):
        torch.testing.assert_close(fast_grad, reference_grad, atol=1e-6, rtol=1e-5)


def test_gradient_steps_train_as_the_plain_numpy_loop_did():
    """Same batches (the learner's generator), same weighted loss, same clipping and steps."""
    dataset, pool, n_steps = _cartpole_data(), np.arange(300), 30
    learner, policy = WarmStartFTL(gradient_steps=n_steps, batch_size=16), _mlp_policy()
    learner.setup(policy, policy.optimizer, seed=7)
    learner.update(dataset, pool, 1)
    reference = _mlp_policy()
    rng = np.random.default_rng(7)
    for _ in range(n_steps):
        batch = batch_to_torch(dataset.get(np.sort(rng.integers(0, 300, size=16))), "cpu")
        losses = -reference.get_distribution(batch["obs"]).log_prob(batch["actions"])
        loss = (losses * batch["weights"]).sum() / batch["weights"].sum()
        reference.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(reference.parameters(), 10.0)
        reference.optimizer.step()
    for trained, expected in zip(policy.parameters(), reference.parameters(), strict=True):
        torch.testing.assert_close(trained, expected, atol=1e-5, rtol=1e-4)
    untrained = _mlp_policy().parameters()
    assert any(not torch.equal(p, q) for p, q in zip(policy.parameters(), untrained, strict=True))


def _attached(name: str):
    if name == "convex_ftl":
        torch.manual_seed(0)
        policy = LinearPolicy(
            CARTPOLE.observation_space, CARTPOLE.action_space, lambda _: 0.0, loss="logistic"
        )
        learner = ConvexFTL(max_iter=5)
    else:
        policy = _mlp_policy()
        kwargs = {"n_epochs": 1} if name == "ftl" else {"gradient_steps": 20}
        learner = LEARNERS[name](**kwargs)
    learner.setup(policy, getattr(policy, "optimizer", None), seed=0)
    return learner, policy


@pytest.mark.parametrize("name", ["warm_ftl", "ftl", "ftrl", "ogd", "convex_ftl"])
def test_sample_losses_are_per_sample_and_average_to_mean_loss(name):
    learner, policy = _attached(name)
    dataset = _cartpole_data()
    learner.update(dataset, np.arange(len(dataset)), 1)
    indices = np.array([250, 3, 77, 3, 120])
    losses = learner.sample_losses(dataset, indices)
    assert losses.shape == (5,) and losses.dtype == np.float64 and losses[1] == losses[3]
    policy.train(False)
    with torch.no_grad():
        one_by_one = [
            float(learner.loss_fn(policy, batch_to_torch(dataset.get(np.array([i])), "cpu"))[0])
            for i in indices
        ]
    np.testing.assert_allclose(losses, one_by_one, rtol=1e-5, atol=1e-6)
    weights = dataset.weights[indices].astype(np.float64)
    assert learner.mean_loss(dataset, indices) == pytest.approx(losses @ weights / weights.sum())
    assert learner.sample_losses(dataset, np.arange(0)).shape == (0,)
    policy.train(True)
    policy.zero_grad(set_to_none=True)
    learner.sample_losses(dataset, indices)
    assert policy.training, "scoring restores the policy's mode"
    assert all(p.grad is None for p in policy.parameters()), "scoring takes no gradient"


def test_the_default_schedule_spends_steps_where_the_dataset_is_large():
    learner = WarmStartFTL()
    assert [learner.steps_for(n) for n in (1, 500, 1920, 3000, 6400, 50_000)] == [
        300,  # the fewest: a first round of a few hundred labels still gets fitted
        300,
        300,
        469,  # ten passes of 64 over 3,000 samples, rounded up
        1000,
        1000,  # the most: a round's cost stays bounded
    ]
    assert WarmStartFTL(max_epochs=2).steps_for(50_000) == 1000
    assert WarmStartFTL(max_epochs=2).steps_for(16_000) == 500
    assert WarmStartFTL(batch_size=256).steps_for(12_800) == 500
    # A count the user gives is taken every round, whatever |D|.
    assert {WarmStartFTL(gradient_steps=40).steps_for(n) for n in (1, 10**6)} == {40}
    assert FTRL().steps_for(3000) == 469 and FTRL(gradient_steps=7).steps_for(3000) == 7


def test_a_round_takes_and_logs_the_steps_of_its_schedule():
    dataset = _cartpole_data(n=3000)
    learner, policy = WarmStartFTL(), _mlp_policy()
    learner.setup(policy, policy.optimizer, seed=0)
    spy = []
    original = learner._stepper

    def counting_stepper(*args):
        step = original(*args)

        def counted(batch):
            spy.append(len(batch["actions"]))
            return step(batch)

        return counted

    learner._stepper = counting_stepper
    stats = learner.update(dataset, np.arange(3000), 1)
    assert len(spy) == 469 and stats["gradient_steps"] == 469.0


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"gradient_steps": 500, "max_epochs": 5}, "pass one of the two"),
        ({"max_epochs": 0}, "max_epochs must be a positive number"),
        ({"gradient_steps": 0}, "gradient_steps must be a positive integer"),
    ],
)
def test_schedule_arguments_that_contradict_or_cannot_work_are_refused(kwargs, words):
    with pytest.raises(ValueError, match=words):
        WarmStartFTL(**kwargs)


def test_a_trainer_records_the_schedule_and_its_steps_per_round():
    model = _dagger(None, learner_kwargs={"max_epochs": 1}).learn(600)
    # 200 labels a round: the schedule's floor of 300 steps, the same 300 in every round here.
    assert [row["gradient_steps"] for row in model.round_history] == [300.0, 300.0, 300.0]
    assert model.learner.hyperparameters()["max_epochs"] == 1
    assert model.learner.hyperparameters()["gradient_steps"] is None


def test_an_adam_left_at_the_default_kernel_steps_with_the_fused_one():
    policy = _mlp_policy()
    assert policy.optimizer.param_groups[0]["fused"] is None
    learner = WarmStartFTL(gradient_steps=1)
    learner.setup(policy, policy.optimizer)
    assert learner.optimizer is policy.optimizer  # changed in place: the one saved with a model
    assert all(group["fused"] for group in policy.optimizer.param_groups)
    state = policy.optimizer.state_dict()
    restored = _mlp_policy()
    restored.optimizer.load_state_dict(state)
    assert restored.optimizer.param_groups[0]["fused"] is True


@pytest.mark.parametrize(
    "make",
    [
        lambda params: torch.optim.Adam(params, lr=1e-3, foreach=True),  # the user's choice
        lambda params: torch.optim.Adam(params, lr=1e-3, foreach=False),
        lambda params: torch.optim.SGD(params, lr=1e-3),  # no fused kernel of the same update
    ],
    ids=["foreach", "for-loop", "sgd"],
)
def test_an_optimizer_the_user_configured_is_left_as_it_is(make):
    policy = _mlp_policy()
    optimizer = make(policy.parameters())
    before = [dict(group, params=None) for group in optimizer.param_groups]
    WarmStartFTL(gradient_steps=1).setup(policy, optimizer)
    assert [dict(group, params=None) for group in optimizer.param_groups] == before
