"""Hedge over a finite set of fixed policies (reference §3.1)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn

from dagger_gym.data import AggregatedDataset
from dagger_gym.learners.hedge import Hedge
from dagger_gym.policies.linear import LinearPolicy
from dagger_gym.policies.mixture import MixturePolicy

D, K = 3, 3


class FixedRule(nn.Module):
    """A fixed linear rule ``argmax(x @ W)`` with the 0-1 imitation loss."""

    def __init__(self, weight: np.ndarray) -> None:
        super().__init__()
        self.register_buffer("weight", torch.as_tensor(weight, dtype=torch.float32))

    def imitation_loss(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return ((obs.float() @ self.weight).argmax(dim=1) != actions).float()


class StandInMixture(nn.Module):
    """What Hedge needs of dagger_gym.policies.MixturePolicy: components and set_weights."""

    def __init__(self, components) -> None:
        super().__init__()
        self.components = nn.ModuleList(components)
        self.history: list[list[float]] = []

    def set_weights(self, weights) -> None:
        self.history.append(list(weights))


def _rules(seed: int = 0) -> list[FixedRule]:
    rng = np.random.default_rng(seed)
    return [FixedRule(rng.normal(size=(D, K))) for _ in range(3)]


def _dataset() -> AggregatedDataset:
    return AggregatedDataset(
        gym.spaces.Box(-np.inf, np.inf, (D,), np.float32), gym.spaces.Discrete(K)
    )


def _add_round(dataset, teacher: FixedRule, round_number: int, rng, n: int = 200) -> np.ndarray:
    start = len(dataset)
    obs = rng.normal(size=(n, D)).astype(np.float32)
    labels = (torch.as_tensor(obs) @ teacher.weight).argmax(dim=1).numpy()
    dataset.extend(obs, labels, round_number=round_number, episodes=np.zeros(n), steps=np.arange(n))
    return np.arange(start, len(dataset))


def _run(hedge: Hedge, rules, n_rounds: int, teacher_index: int = 1):
    mixture = StandInMixture(rules)
    hedge.setup(mixture, None)
    dataset, rng = _dataset(), np.random.default_rng(1)
    stats = []
    for i in range(1, n_rounds + 1):
        new = _add_round(dataset, rules[teacher_index], i, rng)
        stats.append(hedge.update(dataset, new, i))
    return mixture, stats


def test_the_weight_of_the_candidate_that_matches_the_labels_goes_above_0_9():
    rules = _rules()
    mixture, stats = _run(Hedge(rules, eta=1.0), rules, n_rounds=8)
    final = np.asarray(mixture.history[-1])
    assert final[1] > 0.9 and final.argmax() == 1
    assert stats[-1]["hedge_weight_max"] == pytest.approx(final[1])
    assert stats[-1]["hedge_best"] == 1.0
    assert stats[-1]["train_loss"] < 0.1  # the mixture's expected 0-1 loss on D_i
    weights_on_teacher = [w[1] for w in mixture.history]
    assert all(np.diff(weights_on_teacher) > 0)


def test_weights_always_sum_to_one_and_start_uniform():
    rules = _rules(seed=3)
    mixture, _ = _run(Hedge(rules, eta=5.0), rules, n_rounds=6)
    np.testing.assert_allclose(mixture.history[0], [1 / 3] * 3)
    for weights in mixture.history:
        assert np.all(np.asarray(weights) >= 0)
        assert sum(weights) == pytest.approx(1.0)


def test_eta_zero_keeps_the_weights_uniform():
    rules = _rules()
    mixture, _ = _run(Hedge(rules, eta=0.0), rules, n_rounds=4)
    for weights in mixture.history:
        np.testing.assert_allclose(weights, [1 / 3] * 3)


def test_large_losses_are_clipped_and_never_underflow():
    class Huge(FixedRule):
        def imitation_loss(self, obs, actions):
            return 1e6 * super().imitation_loss(obs, actions)

    rules = [Huge(r.weight.numpy()) for r in _rules()]
    hedge = Hedge(rules, eta=1e3, loss_max=10.0)
    mixture, _ = _run(hedge, rules, n_rounds=20)
    assert np.all(np.isfinite(mixture.history[-1]))
    assert hedge.cumulative_losses.max() <= 20 * 10.0
    assert mixture.history[-1][1] == pytest.approx(1.0)


def test_candidates_default_to_the_mixture_components_and_errors_name_the_fix():
    rules = _rules()
    hedge = Hedge(eta=1.0)
    mixture, _ = _run(hedge, rules, n_rounds=3)
    assert hedge.candidates == list(mixture.components)
    with pytest.raises(TypeError, match="set_weights.*MixturePolicy"):
        Hedge(rules).setup(nn.Linear(2, 2), None)
    with pytest.raises(ValueError, match="eta"):
        Hedge(rules, eta=-1.0)
    eta = Hedge.tuned_eta(n_candidates=3, n_rounds=100, loss_max=1.0)
    assert eta == pytest.approx(np.sqrt(8 * np.log(3) / 100))


def test_mean_loss_is_the_mixtures_expected_loss():
    rules = _rules()
    hedge = Hedge(rules, eta=1.0)
    _run(hedge, rules, n_rounds=2)
    dataset, rng = _dataset(), np.random.default_rng(5)
    new = _add_round(dataset, rules[1], 1, rng)
    expected = float(hedge.weights @ hedge.candidate_losses(dataset, new))
    assert hedge.mean_loss(dataset, new) == pytest.approx(expected)
    assert np.isnan(hedge.mean_loss(dataset, np.arange(0)))


def test_sample_losses_are_the_mixtures_expected_loss_on_each_sample():
    rules = _rules()
    hedge = Hedge(rules, eta=1.0)
    _run(hedge, rules, n_rounds=2)
    dataset, rng = _dataset(), np.random.default_rng(6)
    new = _add_round(dataset, rules[1], 1, rng)
    indices = new[::-1][:50]  # any order: the losses come back in it
    losses = hedge.sample_losses(dataset, indices)
    obs = torch.as_tensor(dataset.observations[indices])
    actions = torch.as_tensor(dataset.actions[indices])
    per_rule = np.stack([rule.imitation_loss(obs, actions).numpy() for rule in rules])
    np.testing.assert_allclose(losses, hedge.weights @ per_rule)
    assert len(set(np.round(losses, 6))) > 1, "the rules should disagree on some samples"
    assert hedge.mean_loss(dataset, indices) == pytest.approx(losses.mean())


def test_hedge_drives_the_real_mixture_policy():

    obs_space = gym.spaces.Box(-np.inf, np.inf, (D,), np.float32)
    spec = {"policy_class": LinearPolicy, "kwargs": {"loss": "logistic"}}
    mixture = MixturePolicy(
        obs_space, gym.spaces.Discrete(K), lambda _: 0.0, component_specs=[spec] * 3
    )
    teacher = mixture.components[2]
    with torch.no_grad():
        teacher.linear.weight.mul_(20.0)  # a confident rule: small logistic loss on its labels
    hedge = Hedge(eta=1.0)
    hedge.setup(mixture, None)
    dataset, rng = _dataset(), np.random.default_rng(0)
    for i in range(1, 6):
        obs = rng.normal(size=(200, D)).astype(np.float32)
        labels = teacher.predict(obs, deterministic=True)[0]
        start = len(dataset)
        dataset.extend(obs, labels, round_number=i, episodes=np.zeros(200), steps=np.arange(200))
        hedge.update(dataset, np.arange(start, len(dataset)), i)
    assert mixture.weights[2] > 0.9
    assert mixture.weights.sum() == pytest.approx(1.0)
