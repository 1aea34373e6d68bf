"""EnsemblePolicy: batched member scores, the cache, pooled actions, disagreement, bootstrap."""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.policies import (
    ActorCriticCnnPolicy,
    ActorCriticPolicy,
    MultiInputActorCriticPolicy,
)

from dagger_gym.learners import imitation_losses
from dagger_gym.learners.base import use_fused_kernel
from dagger_gym.policies.ensemble import BootstrapTable, EnsemblePolicy, bootstrap_weights

torch.set_num_threads(1)

BOX_OBS = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
DICT_OBS = gym.spaces.Dict(
    {
        "position": gym.spaces.Box(-1.0, 1.0, (3,), np.float32),
        "mode": gym.spaces.Discrete(4),
    }
)
DISCRETE = gym.spaces.Discrete(3)
BOX = gym.spaces.Box(np.array([-2.0, 0.0], np.float32), np.array([2.0, 1.0], np.float32))
MULTI_BINARY = gym.spaces.MultiBinary(3)
SMALL = {"net_arch": [16]}


def lr(_: float) -> float:
    return 1e-2


def ensemble(action_space=DISCRETE, observation_space=BOX_OBS, **kwargs) -> EnsemblePolicy:
    kwargs.setdefault("n_members", 3)
    kwargs.setdefault("member_kwargs", SMALL)
    kwargs.setdefault("seed", 0)
    return EnsemblePolicy(observation_space, action_space, lr, **kwargs)


def box_obs(n: int = 6, seed: int = 0) -> torch.Tensor:
    return torch.as_tensor(np.random.default_rng(seed).uniform(-1, 1, (n, 4)), dtype=torch.float32)


def dict_obs(n: int = 6, seed: int = 0) -> dict[str, torch.Tensor]:
    rng = np.random.default_rng(seed)
    return {
        "position": torch.as_tensor(rng.uniform(-1, 1, (n, 3)), dtype=torch.float32),
        "mode": torch.as_tensor(rng.integers(0, 4, n)),
    }


def make_identical(policy: EnsemblePolicy) -> None:
    state = policy.members[0].state_dict()
    for member in policy.members:
        member.load_state_dict(state)


# ---------------------------------------------------------------------- member scores
@pytest.mark.parametrize("action_space", [DISCRETE, BOX, MULTI_BINARY])
def test_vmapped_scores_equal_the_loop_on_box_observations(action_space):
    policy = ensemble(action_space)
    obs = box_obs()
    with torch.no_grad():
        batched = policy.member_scores(obs)
        loop = policy.member_scores_loop(obs)
    assert batched.shape == (3, 6, int(np.prod(action_space.shape or (3,))))
    torch.testing.assert_close(batched, loop, atol=1e-5, rtol=0)
    assert policy._cache.stacked is not None and not policy._cache.vmap_failed


def test_vmapped_scores_equal_the_loop_on_dict_observations():
    policy = ensemble(BOX, DICT_OBS, member_class=MultiInputActorCriticPolicy)
    obs = dict_obs()
    with torch.no_grad():
        batched = policy.member_scores(obs)
        loop = policy.member_scores_loop(obs)
    assert batched.shape == (3, 6, 2)
    torch.testing.assert_close(batched, loop, atol=1e-5, rtol=0)
    assert not policy._cache.vmap_failed
    # numpy Dict observations go through SB3's conversion (one-hot of the Discrete key inside)
    numpy_obs = {key: value.numpy() for key, value in obs.items()}
    expected = np.clip(loop.numpy(), BOX.low, BOX.high)
    np.testing.assert_allclose(policy.member_actions(numpy_obs), expected, atol=1e-5)


def test_scores_are_differentiable_with_gradients_enabled():
    policy = ensemble(BOX)
    policy.member_scores(box_obs()).sum().backward()
    for member in policy.members:
        assert member.action_net.weight.grad is not None
        assert member.action_net.weight.grad.abs().sum() > 0
    assert policy._cache.stacked is None  # nothing cached from the differentiable path


def test_members_differ_at_init_and_seeds_rebuild_them():
    policy = ensemble(DISCRETE)
    weights = [member.action_net.weight.detach() for member in policy.members]
    assert not torch.equal(weights[0], weights[1])
    assert not torch.equal(weights[1], weights[2])
    with torch.no_grad():
        scores = policy.member_scores(box_obs())
    assert not torch.allclose(scores[0], scores[1])
    again = ensemble(DISCRETE)
    for a, b in zip(policy.parameters(), again.parameters(), strict=True):
        assert torch.equal(a, b)
    # seeding forks the global generator: it is left as it was
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    ensemble(DISCRETE)
    assert torch.equal(torch.rand(3), expected)


# ---------------------------------------------------------------------- the cache
@pytest.mark.parametrize("fused", [False, True])
def test_an_optimizer_step_on_the_bootstrap_loss_refreshes_the_scores(fused):
    policy = ensemble(BOX)
    if fused:  # the learners' kernel: it does not bump the parameters' versions
        use_fused_kernel(policy.optimizer)
    obs = box_obs()
    batch = {"obs": obs, "actions": torch.zeros(6, 2)}
    with torch.no_grad():
        before = policy.member_scores(obs)
    weights = torch.as_tensor(bootstrap_weights(3, 6, np.random.default_rng(0)))
    policy.optimizer.zero_grad()
    policy.bootstrap_loss(batch, weights).mean().backward()
    policy.optimizer.step()
    with torch.no_grad():
        after = policy.member_scores(obs)
        loop = policy.member_scores_loop(obs)
    assert not torch.allclose(before, after)
    torch.testing.assert_close(after, loop, atol=1e-5, rtol=0)


def test_loads_and_in_place_edits_refresh_the_scores():
    policy = ensemble(DISCRETE)
    other = ensemble(DISCRETE, seed=7)
    obs = box_obs()

    def check() -> None:
        with torch.no_grad():
            torch.testing.assert_close(
                policy.member_scores(obs), policy.member_scores_loop(obs), atol=1e-5, rtol=0
            )

    check()
    with torch.no_grad():
        policy.members[1].action_net.bias.add_(1.0)
    check()
    policy.members[2].load_state_dict(other.members[2].state_dict())
    check()
    policy.load_state_dict(other.state_dict(), assign=True)
    check()
    policy.members[0].action_net.weight.data = torch.randn_like(policy.members[0].action_net.weight)
    check()
    # predict's train(False) at every call keeps the cache; leaving training mode drops it
    policy.predict(obs.numpy(), deterministic=True)
    cached = policy._cache.stacked
    policy.predict(obs.numpy(), deterministic=True)
    assert policy._cache.stacked is cached
    policy.train(True)
    policy.train(False)
    assert policy._cache.stacked is None


def test_the_loop_takes_over_where_vmap_fails(monkeypatch):
    policy = ensemble(DISCRETE)
    obs = box_obs()

    def broken(_obs):
        raise RuntimeError("vmap: not supported")

    monkeypatch.setattr(policy, "_member_scores_vmap", broken)
    with pytest.warns(RuntimeWarning, match="one member at a time"), torch.no_grad():
        scores = policy.member_scores(obs)
    torch.testing.assert_close(scores, policy.member_scores_loop(obs))
    assert policy._cache.vmap_failed
    with torch.no_grad():
        policy.member_scores(obs)  # no second warning: the loop is used from now on


# ---------------------------------------------------------------------- actions
def test_predict_pools_discrete_members_by_mean_probability():
    policy = ensemble(DISCRETE, n_members=4)
    obs = box_obs(32)
    with torch.no_grad():
        scores = policy.member_scores(obs).numpy()
    probabilities = np.exp(scores) / np.exp(scores).sum(axis=-1, keepdims=True)
    expected = probabilities.mean(axis=0).argmax(axis=-1)
    actions, _ = policy.predict(obs.numpy(), deterministic=True)
    np.testing.assert_array_equal(actions, expected)
    np.testing.assert_array_equal(policy.member_actions(obs), scores.argmax(axis=-1))
    assert policy.member_actions(obs).dtype == DISCRETE.dtype


def test_predict_pools_box_members_by_mean_of_means():
    policy = ensemble(BOX, member_kwargs={"net_arch": [16], "log_std_init": -1.0})
    obs = box_obs(16)
    with torch.no_grad():
        policy.members[0].action_net.bias.add_(3.0)  # beyond the bounds: clipped after pooling
        scores = policy.member_scores(obs).numpy()
    expected = np.clip(scores.mean(axis=0), BOX.low, BOX.high)
    actions, _ = policy.predict(obs.numpy(), deterministic=True)
    np.testing.assert_allclose(actions, expected, atol=1e-6)
    np.testing.assert_allclose(
        policy.member_actions(obs), np.clip(scores, BOX.low, BOX.high), atol=1e-6
    )


def test_predict_pools_multi_binary_members_by_mean_probability():
    policy = ensemble(MULTI_BINARY, n_members=4)
    obs = box_obs(32)
    with torch.no_grad():
        scores = policy.member_scores(obs).numpy()
    expected = (1.0 / (1.0 + np.exp(-scores))).mean(axis=0) > 0.5
    actions, _ = policy.predict(obs.numpy(), deterministic=True)
    np.testing.assert_array_equal(actions, expected.astype(np.float32))
    np.testing.assert_array_equal(policy.member_actions(obs), (scores > 0).astype(np.int8))


def test_stochastic_actions_are_valid_actions():
    for space in (DISCRETE, BOX, MULTI_BINARY):
        policy = ensemble(space)
        actions, _ = policy.predict(box_obs(5).numpy(), deterministic=False)
        assert actions.shape == (5, *space.shape)
        assert all(space.contains(np.asarray(a, dtype=space.dtype)) for a in actions)


# ---------------------------------------------------------------------- disagreement
@pytest.mark.parametrize("action_space", [DISCRETE, BOX, MULTI_BINARY])
def test_disagreement_is_zero_for_identical_members_only(action_space):
    policy = ensemble(action_space)
    obs = box_obs(10)
    spread = policy.disagreement(obs.numpy())
    assert spread.shape == (10,) and spread.dtype == np.float64
    assert np.all(spread > 0)
    make_identical(policy)
    np.testing.assert_allclose(policy.disagreement(obs.numpy()), 0.0, atol=1e-12)


def test_disagreement_by_hand():
    obs = box_obs(8)
    policy = ensemble(BOX)
    with torch.no_grad():
        means = np.clip(policy.member_scores(obs).numpy(), BOX.low, BOX.high)
    half_range = (BOX.high - BOX.low) / 2
    np.testing.assert_allclose(
        policy.disagreement(obs), (means / half_range).var(axis=0).mean(axis=-1), rtol=1e-5
    )
    policy = ensemble(DISCRETE)
    with torch.no_grad():
        probabilities = torch.softmax(policy.member_scores(obs), dim=-1).numpy()
    np.testing.assert_allclose(
        policy.disagreement(obs), probabilities.var(axis=0).sum(axis=-1), rtol=1e-5
    )


def test_disagreement_of_unbounded_box_actions_is_unscaled():
    unbounded = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)
    policy = ensemble(unbounded)
    obs = box_obs(4)
    with torch.no_grad():
        means = policy.member_scores(obs).numpy()
    np.testing.assert_allclose(policy.disagreement(obs), means.var(axis=0).mean(axis=-1), rtol=1e-5)


# ---------------------------------------------------------------------- losses
def test_losses_per_member_bootstrap_and_mean():
    policy = ensemble(DISCRETE)
    obs = box_obs(5)
    actions = torch.tensor([0, 1, 2, 1, 0])
    batch = {"obs": obs, "actions": actions}
    per_member = policy.imitation_losses_per_member(batch)
    assert per_member.shape == (3, 5)
    for k, member in enumerate(policy.members):
        torch.testing.assert_close(per_member[k], imitation_losses(member, batch))
    weights = torch.as_tensor(bootstrap_weights(3, 5, 1))
    torch.testing.assert_close(
        policy.bootstrap_loss(batch, weights), (weights * per_member).sum(dim=0)
    )
    # the default learner's loss: the ensemble's own imitation_loss, the members' mean
    torch.testing.assert_close(imitation_losses(policy, batch), per_member.mean(dim=0))
    with pytest.raises(ValueError, match="one weight per member and sample"):
        policy.bootstrap_loss(batch, torch.ones(2, 5))


# ---------------------------------------------------------------------- bootstrap weights
def test_bootstrap_weights_are_poisson_counts():
    weights = bootstrap_weights(4, 5000, np.random.default_rng(0))
    assert weights.shape == (4, 5000)
    assert np.all(weights == np.round(weights)) and weights.min() >= 0
    assert abs(weights.mean() - 1.0) < 0.05 and abs(weights.var() - 1.0) < 0.1
    np.testing.assert_array_equal(weights, bootstrap_weights(4, 5000, 0))


def test_bootstrap_table_is_deterministic_and_order_independent():
    rows = np.array([5, 3000, 17, 1024, 5])
    grown = BootstrapTable(3, seed=11)
    grown.weights(np.arange(10))
    grown.weights(np.arange(2000))
    first = grown.weights(rows)
    direct = BootstrapTable(3, seed=11).weights(rows)
    assert first.shape == (3, 5)
    np.testing.assert_array_equal(first, direct)
    np.testing.assert_array_equal(first[:, 0], first[:, 4])
    reverse = BootstrapTable(3, seed=11)
    reverse.weights(np.array([4000]))
    np.testing.assert_array_equal(reverse.weights(rows), first)
    assert not np.array_equal(BootstrapTable(3, seed=12).weights(rows), first)
    assert BootstrapTable(3).weights(np.array([], dtype=np.int64)).shape == (3, 0)
    with pytest.raises(ValueError, match="non-negative"):
        grown.weights(np.array([-1]))


def test_bootstrap_table_state_is_plain_arrays():
    table = BootstrapTable(2)  # fresh entropy: recorded in the state
    table.weights(np.arange(1500))
    state = table.state()
    assert all(isinstance(value, np.ndarray) for value in state.values())
    restored = BootstrapTable.from_state(state)
    rows = np.array([0, 1499, 5000, 9000])
    np.testing.assert_array_equal(restored.weights(rows), table.weights(rows))
    assert len(restored) == len(table)


# ---------------------------------------------------------------------- saving
def test_constructor_parameters_and_state_dict_rebuild_the_policy(tmp_path):
    policy = ensemble(BOX, DICT_OBS, member_class=MultiInputActorCriticPolicy, seed=None)
    params = policy._get_constructor_parameters()
    assert params["member_class"] is MultiInputActorCriticPolicy
    assert params["n_members"] == 3 and params["member_kwargs"] == SMALL
    fresh = EnsemblePolicy(**params)
    obs = {key: value.numpy() for key, value in dict_obs(7).items()}
    assert not np.allclose(fresh.member_actions(obs), policy.member_actions(obs))
    fresh.load_state_dict(policy.state_dict())
    np.testing.assert_array_equal(fresh.member_actions(obs), policy.member_actions(obs))
    np.testing.assert_array_equal(
        fresh.predict(obs, deterministic=True)[0], policy.predict(obs, deterministic=True)[0]
    )
    path = tmp_path / "ensemble.pt"
    policy.save(str(path))
    loaded = EnsemblePolicy.load(str(path), device="cpu")
    np.testing.assert_array_equal(loaded.member_actions(obs), policy.member_actions(obs))
    assert not any(key.startswith("_") for key in policy.state_dict())


# ---------------------------------------------------------------------- errors
def test_bad_member_class_names_the_fix():
    with pytest.raises(ValueError, match="member_class=ActorCriticPolicy"):
        ensemble(member_class=torch.nn.Linear)
    with pytest.raises(ValueError, match="pass the class itself"):
        ensemble(member_class="MlpPolicy")
    with pytest.raises(ValueError, match="MultiInputActorCriticPolicy"):
        ensemble(observation_space=DICT_OBS, member_class=ActorCriticPolicy)


def test_bad_n_members_names_the_fix():
    with pytest.raises(ValueError, match="n_members=2 or more"):
        ensemble(n_members=1)
    with pytest.raises(ValueError, match="integer"):
        ensemble(n_members=2.5)


def test_unsupported_action_spaces_and_distributions():
    with pytest.raises(ValueError, match="Discrete, Box and MultiBinary"):
        ensemble(gym.spaces.MultiDiscrete([2, 3]))
    with pytest.raises(ValueError, match="drop use_sde"):
        ensemble(BOX, member_kwargs={"net_arch": [16], "use_sde": True})


def test_cnn_members_are_accepted():
    image = gym.spaces.Box(0, 255, (3, 36, 36), np.uint8)
    policy = EnsemblePolicy(
        image,
        DISCRETE,
        lr,
        member_class=ActorCriticCnnPolicy,
        n_members=2,
        member_kwargs={"net_arch": [8], "features_extractor_kwargs": {"features_dim": 16}},
        seed=0,
    )
    obs = torch.as_tensor(np.random.default_rng(0).integers(0, 256, (2, 3, 36, 36), np.uint8))
    with torch.no_grad():
        torch.testing.assert_close(
            policy.member_scores(obs), policy.member_scores_loop(obs), atol=1e-5, rtol=0
        )


# ---------------------------------------------------------------------- timing (printed)
def test_time_vmap_against_the_loop():
    policy = ensemble(BOX, n_members=5, member_kwargs={"net_arch": [64, 64]})

    def per_call(function, obs, calls: int) -> float:
        """Microseconds per call, the best of three runs (after a warm-up)."""
        best = float("inf")
        with torch.no_grad():
            for _ in range(5):
                function(obs)
            for _ in range(3):
                start = time.perf_counter()
                for _ in range(calls):
                    function(obs)
                best = min(best, (time.perf_counter() - start) / calls * 1e6)
        return best

    for n, calls in ((1, 100), (256, 30)):
        obs = box_obs(n)
        batched = per_call(policy.member_scores, obs, calls)
        loop = per_call(policy.member_scores_loop, obs, calls)
        print(f"K=5 [64, 64] batch {n}: vmap {batched:.0f} us, loop {loop:.0f} us per call")


@pytest.mark.parametrize("space", [DISCRETE, BOX, gym.spaces.MultiBinary(3)], ids=str)
def test_act_and_disagree_is_predict_and_disagreement_in_one_pass(space) -> None:
    policy = ensemble(action_space=space)
    obs = box_obs(9, seed=3).numpy()
    actions, spread = policy.act_and_disagree(obs)
    expected = policy.predict(obs, deterministic=True)[0]
    assert actions.dtype == expected.dtype and actions.shape == expected.shape
    np.testing.assert_array_equal(actions, expected)
    np.testing.assert_allclose(spread, policy.disagreement(obs), rtol=1e-6, atol=1e-12)
