"""LinearPolicy with its strongly convex losses, fitted exactly by ConvexFTL (reference §4.1)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.evaluation import evaluate_policy

from dagger_gym.data import AggregatedDataset
from dagger_gym.learners.convex import ConvexFTL
from dagger_gym.learners.losses import cost_sensitive_losses
from dagger_gym.policies.linear import LinearPolicy

CARTPOLE_LABELS = 1000  # 4 rounds of 250 steps; measured: return 500 for seeds 0, 1, 2
D, K, N = 4, 3, 600


def _constant(_: float) -> float:
    return 1e-3


def _box(d: int = D) -> gym.spaces.Box:
    return gym.spaces.Box(-np.inf, np.inf, (d,), np.float32)


def _blobs(seed: int = 0, n: int = N, k: int = K):
    """Gaussian blobs labelled by their nearest centre: linearly separable by construction."""
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(k, D))
    centres *= 4.0 / np.linalg.norm(centres, axis=1, keepdims=True)
    x = (centres[rng.integers(0, k, n)] + 0.6 * rng.normal(size=(n, D))).astype(np.float32)
    y = np.argmin(((x[:, None, :] - centres[None]) ** 2).sum(-1), axis=1)
    return x, y


def _dataset(obs, actions, action_space, costs=None) -> AggregatedDataset:
    n_costs = None if costs is None else costs.shape[1]
    dataset = AggregatedDataset(_box(obs.shape[1]), action_space, n_costs=n_costs)
    n = len(obs)
    dataset.extend(
        obs, actions, round_number=1, episodes=np.zeros(n), steps=np.arange(n), costs=costs
    )
    return dataset


def _fit(policy, dataset, loss_fn=None, **kwargs) -> dict[str, float]:
    learner = ConvexFTL(**kwargs)
    learner.setup(policy, policy.optimizer, loss_fn=loss_fn)
    return learner.update(dataset, np.arange(len(dataset)), 1)


@pytest.mark.parametrize("loss", ["hinge", "hinge_pairs", "squared_hinge", "logistic", "ridge"])
def test_each_discrete_loss_fits_a_separable_problem_in_one_update(loss):
    x, y = _blobs()
    torch.manual_seed(0)
    policy = LinearPolicy(_box(), gym.spaces.Discrete(K), _constant, loss=loss)
    stats = _fit(policy, _dataset(x, y, gym.spaces.Discrete(K)))  # measured: 0.01-0.06 s
    actions, _ = policy.predict(x, deterministic=True)
    assert actions.shape == (N,)
    assert (actions == y).mean() > 0.95
    assert np.isfinite(stats["train_loss"])


def test_ridge_fits_a_linear_box_target():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(500, D)).astype(np.float32)
    target = (x @ rng.normal(size=(D, 2)) + 0.5).astype(np.float32)
    space = gym.spaces.Box(-100.0, 100.0, (2,), np.float32)
    policy = LinearPolicy(_box(), space, _constant, loss="ridge", l2=1e-6)
    _fit(policy, _dataset(x, target, space))
    actions, _ = policy.predict(x, deterministic=True)
    assert actions.shape == (500, 2)
    assert np.abs(actions - target).max() < 1e-2
    single, _ = policy.predict(x[0], deterministic=True)
    assert single.shape == (2,)


def _two_fits_from_random_inits(loss: str):
    x, y = _blobs(seed=2)
    dataset = _dataset(x, y, gym.spaces.Discrete(K))
    fits = []
    for seed in (0, 1):
        torch.manual_seed(seed)
        policy = LinearPolicy(_box(), gym.spaces.Discrete(K), _constant, loss=loss, l2=1e-2)
        with torch.no_grad():
            for p in policy.parameters():
                p.normal_(0.0, 3.0)
        stats = _fit(policy, dataset, max_iter=500, tolerance_grad=1e-9, tolerance_change=1e-12)
        fits.append((policy, stats["train_loss"]))
    return x, fits


@pytest.mark.parametrize("loss", ["logistic", "ridge"])
def test_the_l2_term_makes_the_minimiser_unique(loss):
    _, ((first, _), (second, _)) = _two_fits_from_random_inits(loss)
    torch.testing.assert_close(first.linear.weight, second.linear.weight, atol=1e-3, rtol=0)


def test_hinge_fits_from_random_inits_agree_in_objective_and_predictions():
    # The hinge is not differentiable: L-BFGS stops within ~1% of the minimum (measured
    # 0.003595 vs 0.003628), which strong convexity (l2 = 1e-2) bounds to ||dW|| <= ~0.08, so
    # the weights agree only to ~5e-2, not 1e-3; the smooth losses above reach 1e-3.
    x, ((first, loss_a), (second, loss_b)) = _two_fits_from_random_inits("hinge")
    assert loss_a == pytest.approx(loss_b, rel=0.02)
    torch.testing.assert_close(first.linear.weight, second.linear.weight, atol=0.1, rtol=0)
    agree = first.predict(x, deterministic=True)[0] == second.predict(x, deterministic=True)[0]
    assert agree.mean() > 0.99


def test_chunked_objective_equals_the_full_batch_one():
    x, y = _blobs(seed=3)
    dataset = _dataset(x, y, gym.spaces.Discrete(K))
    weights = []
    for chunk in (N, 64):
        torch.manual_seed(0)
        policy = LinearPolicy(_box(), gym.spaces.Discrete(K), _constant, loss="logistic")
        learner = ConvexFTL(max_iter=3, chunk_size=chunk)
        learner.setup(policy, policy.optimizer)
        stats = learner.update(dataset, np.arange(N), 1)
        assert stats["train_loss"] == pytest.approx(learner.mean_loss(dataset), rel=1e-4)
        weights.append(policy.linear.weight.detach().clone())
    assert torch.allclose(weights[0], weights[1], atol=1e-4)


def test_cost_sensitive_loss_prefers_the_cheapest_action():
    x, best = _blobs(seed=4)
    rng = np.random.default_rng(4)
    costs = rng.uniform(0.5, 2.0, size=(N, K)).astype(np.float32)
    costs[np.arange(N), best] = 0.0
    costs[:20] = 1.0  # no preference: these samples get weight 0
    policy = LinearPolicy(_box(), gym.spaces.Discrete(K), _constant, loss="hinge")
    _fit(policy, _dataset(x, best, gym.spaces.Discrete(K), costs), loss_fn=cost_sensitive_losses)
    actions, _ = policy.predict(x[20:], deterministic=True)
    assert (actions == best[20:]).mean() > 0.95
    losses = policy.cost_sensitive_loss(torch.as_tensor(x[:20]), torch.as_tensor(costs[:20]))
    assert torch.allclose(losses, policy.regulariser().expand(20))


def test_wrong_loss_and_space_combinations_raise_with_the_options():
    box = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    with pytest.raises(ValueError, match=r"Box.*\['ridge'\]"):
        LinearPolicy(_box(), box, _constant, loss="hinge")
    with pytest.raises(ValueError, match="hinge_pairs.*logistic.*ridge"):
        LinearPolicy(_box(), gym.spaces.Discrete(3), _constant, loss="svm")
    with pytest.raises(ValueError, match="not support.*MlpPolicy"):
        LinearPolicy(_box(), gym.spaces.MultiDiscrete([2, 3]), _constant, loss="ridge")
    with pytest.raises(ValueError, match="l2"):
        LinearPolicy(_box(), gym.spaces.Discrete(2), _constant, l2=-1.0)
    policy = LinearPolicy(_box(), box, _constant, loss="ridge")
    with pytest.raises(ValueError, match="Discrete"):
        policy.cost_sensitive_loss(torch.zeros(1, D), torch.zeros(1, 2))


def _cartpole_dagger(**kwargs):
    from dagger_gym.trainers import DAgger

    return DAgger(
        LinearPolicy,
        "CartPole-v1",
        policy_kwargs={"loss": "logistic"},
        learner=ConvexFTL(),
        n_eval_episodes=0,
        seed=0,
        **kwargs,
    )


def test_save_and_load_inside_a_trainer_keep_the_predictions(tmp_path):
    from dagger_gym.trainers import DAgger

    model = _cartpole_dagger(steps_per_round=500).learn(1000)
    model.save(tmp_path / "linear")
    loaded = DAgger.load(tmp_path / "linear")
    assert isinstance(loaded.policy, LinearPolicy)
    assert loaded.policy.loss == "logistic" and loaded.policy.l2 == model.policy.l2
    obs = np.random.default_rng(0).normal(scale=0.1, size=(256, 4)).astype(np.float32)
    np.testing.assert_array_equal(
        loaded.policy.predict(obs, deterministic=True)[0],
        model.policy.predict(obs, deterministic=True)[0],
    )
    torch.testing.assert_close(
        loaded.policy(torch.as_tensor(obs)), model.policy(torch.as_tensor(obs))
    )


def test_dagger_with_a_linear_policy_imitates_the_cartpole_expert():
    model = _cartpole_dagger(steps_per_round=250).learn(CARTPOLE_LABELS)
    assert len(model.dataset) == CARTPOLE_LABELS
    assert all(r["grad_max"] < 1e-3 for r in model.round_history)  # each round converged
    env = gym.make("CartPole-v1")
    env.reset(seed=2024)
    mean, _ = evaluate_policy(model, env, n_eval_episodes=20, deterministic=True, warn=False)
    assert mean >= 475


@pytest.mark.parametrize("loss", ["hinge", "squared_hinge", "logistic"])
def test_one_linear_classifier_per_button_learns_multibinary_labels(loss):
    """The reference's platformer learner: one linear SVM per button (MultiBinary actions)."""
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(600, D)).astype(np.float32)
    weights = rng.normal(size=(D, 3))
    buttons = (obs @ weights > 0).astype(np.int8)  # linearly separable per button
    space = gym.spaces.MultiBinary(3)
    dataset = AggregatedDataset(_box(), space)
    dataset.extend(obs, buttons, round_number=1, episodes=np.zeros(600), steps=np.arange(600))
    policy = LinearPolicy(_box(), space, _constant, loss=loss, l2=1e-4)
    learner = ConvexFTL()
    learner.setup(policy, None)
    learner.update(dataset, np.arange(600), 1)
    predicted, _ = policy.predict(obs, deterministic=True)
    assert predicted.shape == (600, 3) and space.contains(predicted[0])
    assert np.mean(predicted == buttons) > 0.97
    with pytest.raises(ValueError, match="one binary classifier per button"):
        LinearPolicy(_box(), space, _constant, loss="ridge")
