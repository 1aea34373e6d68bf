"""Inverse optimal control in a given tabular model: closed forms and recovery (reference §5.3)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import check_grad
from scipy.special import logsumexp

from dagger_gym.ioc import (
    demonstration_counts,
    expected_counts,
    max_margin_planning,
    maxent_ioc,
    optimal_policy,
    soft_value_iteration,
)


def _random_mdp(seed: int, n_states: int = 6, n_actions: int = 3, n_features: int = 3):
    rng = np.random.default_rng(seed)
    P = rng.dirichlet(np.full(n_states, 0.5), size=(n_states, n_actions))
    features = rng.uniform(0.0, 1.0, (n_states, n_actions, n_features))
    return P, features, rng


def _sample(P, policy, start, n, rng):
    horizon, n_states, n_actions = policy.shape
    states = np.empty((n, horizon), np.int64)
    actions = np.empty((n, horizon), np.int64)
    s = rng.choice(n_states, size=n, p=start)
    for t in range(horizon):
        u = rng.random(n)
        a = (policy[t, s].cumsum(axis=1) < u[:, None]).sum(axis=1)
        states[:, t], actions[:, t] = s, a
        cumulative = P[s, a].cumsum(axis=1)
        s = (cumulative < rng.random(n)[:, None]).sum(axis=1)
    return states, actions


def test_soft_value_iteration_is_the_log_sum_exp_closed_form_on_one_state():
    P = np.ones((1, 3, 1))
    cost = np.array([[1.0, 2.0, 4.0]])
    Q, V, policy = soft_value_iteration(P, cost, horizon=5)
    softmin = -logsumexp(-cost[0])
    np.testing.assert_allclose(V[:, 0], softmin * np.arange(5, -1, -1))
    np.testing.assert_allclose(policy[0, 0], np.exp(-cost[0]) / np.exp(-cost[0]).sum())
    assert np.allclose(policy.sum(axis=2), 1.0)


def test_the_dual_gradient_is_the_feature_matching_error():
    P, features, rng = _random_mdp(0)
    true_w = np.array([1.0, -0.5, 2.0])
    _, _, policy = soft_value_iteration(P, features @ true_w, 8)
    start = np.full(6, 1 / 6)
    states, actions = _sample(P, policy, start, 50, rng)
    target, start = demonstration_counts(features, states, actions)

    def dual(w):  # the maximum-causal-entropy dual: w . F_demo - E[V_0(s_0)]
        _, V, _ = soft_value_iteration(P, features @ w, 8)
        return float(w @ target - start @ V[0])

    def gradient(w):
        _, _, pi = soft_value_iteration(P, features @ w, 8)
        return target - expected_counts(P, pi, features, start)

    assert check_grad(dual, gradient, np.array([0.3, 0.1, -0.2])) < 1e-5


def test_maxent_recovers_the_weights_and_matches_the_feature_counts():
    P, features, rng = _random_mdp(1)
    true_w = np.array([1.5, -1.0, 0.5])
    _, _, policy = soft_value_iteration(P, features @ true_w, 10)
    states, actions = _sample(P, policy, np.full(6, 1 / 6), 40_000, rng)
    result = maxent_ioc(P, features, states, actions)
    np.testing.assert_allclose(result.weights, true_w, atol=0.05)
    assert result.feature_error < 1e-4  # the optimum matches the demonstrations' counts
    target, _ = demonstration_counts(features, states, actions)
    assert np.linalg.norm(target) > 1.0  # (a match that means something)


def test_max_margin_planning_makes_the_demonstrated_plan_optimal():
    # A deterministic 5 x 1 corridor: actions left, stay, right; the expert walks to the end.
    n = 5
    P = np.zeros((n, 3, n))
    for s in range(n):
        for a, move in enumerate((-1, 0, 1)):
            P[s, a, min(max(s + move, 0), n - 1)] = 1.0
    features = np.zeros((n, 3, 2))
    features[:, :, 0] = 1.0  # time spent
    features[n - 1, :, 0] = 0.0  # the goal is free
    features[:, 1, 1] = 1.0  # standing still
    true_w = np.array([1.0, 0.2])
    expert = optimal_policy(P, features @ true_w, 6)
    states, actions = _sample(P, expert, np.eye(n)[0], 1, np.random.default_rng(0))
    assert states[0, -1] == n - 1  # the expert reaches the goal
    result = max_margin_planning(P, features, states, actions)
    assert result.feature_error < 1e-9  # its plan is the expert's, count for count
    learned = optimal_policy(P, features @ result.weights, 6)
    again, _ = _sample(P, learned, np.eye(n)[0], 1, np.random.default_rng(0))
    np.testing.assert_array_equal(again, states)
    assert result.weights[0] > 0  # time costs


def test_bad_models_and_demonstrations_are_refused():
    P, features, _ = _random_mdp(2)
    states = np.zeros((2, 4), np.int64)
    with pytest.raises(ValueError, match="must be a distribution"):
        maxent_ioc(P * 2, features, states, states)
    with pytest.raises(ValueError, match="features must be"):
        maxent_ioc(P, features[:3], states, states)
    with pytest.raises(ValueError, match="of one shape"):
        maxent_ioc(P, features, states, states[:, :2])
