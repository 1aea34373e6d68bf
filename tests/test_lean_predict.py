"""The lean deterministic predict of collection and evaluation: predict's actions, cheaper."""

from __future__ import annotations

import gc

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.policies import (
    ActorCriticCnnPolicy,
    ActorCriticPolicy,
    MultiInputActorCriticPolicy,
)
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from dagger_gym.policies import LinearPolicy, MixturePolicy, lean_predictor, predict_actions
from dagger_gym.policies import lean as lean_module
from dagger_gym.trainers.loop.evaluation import RoundEvaluator

BOX_OBS = gym.spaces.Box(-np.inf, np.inf, (4,), np.float32)


def _constant(_: float) -> float:
    return 1e-3


def _observations(space: gym.Space, n: int, seed: int = 0):
    """``n`` observations of ``space``, spread wide (several actions are each one's best)."""
    space.seed(seed)
    if isinstance(space, gym.spaces.Dict):
        return {key: _observations(sub, n, seed + i) for i, (key, sub) in enumerate(space.items())}
    if isinstance(space, gym.spaces.Box) and not np.isfinite(space.low).all():
        rng = np.random.default_rng(seed)
        return (3.0 * rng.normal(size=(n, *space.shape))).astype(space.dtype)
    return np.stack([space.sample() for _ in range(n)])


def _same_as_predict(policy, obs) -> np.ndarray:
    expected, _ = policy.predict(obs, deterministic=True)
    actions = predict_actions(policy, obs, deterministic=True)
    assert actions.dtype == expected.dtype and actions.shape == expected.shape
    np.testing.assert_array_equal(actions, expected)
    return actions


def _randomised(policy: nn.Module, scale: float = 1.0, seed: int = 0) -> nn.Module:
    """Weights far from SB3's small initial action net, so that the actions vary."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for parameter in policy.parameters():
            parameter.copy_(scale * torch.randn(parameter.shape, generator=generator))
    return policy


@pytest.mark.parametrize("n", [1, 10, 50, 200])  # 2 logits a row: both sides of the numpy check
@pytest.mark.parametrize("n_actions", [2, 5])
def test_mlp_policy_on_discrete_actions_gives_predicts_actions(n, n_actions):
    policy = _randomised(ActorCriticPolicy(BOX_OBS, gym.spaces.Discrete(n_actions), _constant))
    predictor = lean_predictor(policy)
    assert predictor is not None and predictor.mode == "argmax"
    actions = _same_as_predict(policy, _observations(BOX_OBS, n))
    if n >= 50:
        assert len(np.unique(actions)) > 1  # the comparison is not of one constant action


@pytest.mark.parametrize("n", [1, 10, 100])
def test_mlp_policy_on_box_actions_gives_predicts_clipped_means(n):
    space = gym.spaces.Box(-1.0, 2.0, (3,), np.float32)
    policy = _randomised(ActorCriticPolicy(BOX_OBS, space, _constant), scale=2.0)
    assert lean_predictor(policy).mode == "mean"
    actions = _same_as_predict(policy, _observations(BOX_OBS, n))
    if n == 100:
        assert (actions == -1.0).any() and (actions == 2.0).any()  # clipped on both sides


@pytest.mark.parametrize(
    ("action_space", "loss"),
    [
        (gym.spaces.Discrete(4), "hinge"),
        (gym.spaces.Discrete(4), "hinge_pairs"),
        (gym.spaces.Box(-0.5, 0.5, (2,), np.float32), "ridge"),
        (gym.spaces.MultiBinary(3), "hinge"),
    ],
)
def test_linear_policy_gives_predicts_actions(action_space, loss):
    policy = _randomised(LinearPolicy(BOX_OBS, action_space, _constant, loss=loss))
    assert lean_predictor(policy).mode == "_predict"
    for n in (1, 7, 100):
        _same_as_predict(policy, _observations(BOX_OBS, n, seed=n))


def test_dict_observations_go_through_the_combined_extractor():
    space = gym.spaces.Dict(
        {
            "position": gym.spaces.Box(-np.inf, np.inf, (3,), np.float32),
            "mode": gym.spaces.Discrete(4),
            "flags": gym.spaces.MultiBinary(2),
        }
    )
    for action_space in (gym.spaces.Discrete(3), gym.spaces.Box(-1.0, 1.0, (2,), np.float32)):
        policy = _randomised(MultiInputActorCriticPolicy(space, action_space, _constant))
        assert lean_predictor(policy).mode in {"argmax", "mean"}
        for n in (1, 16):
            _same_as_predict(policy, _observations(space, n, seed=n))
    # An unbatched dict: predict's own handling.
    obs = _observations(space, 4)
    unbatched = {key: value[0] for key, value in obs.items()}
    _same_as_predict(policy, unbatched)


def test_images_the_policy_takes_as_they_are_and_others_through_predict():
    space = gym.spaces.Box(0, 255, (3, 36, 36), np.uint8)
    policy = _randomised(ActorCriticCnnPolicy(space, gym.spaces.Discrete(3), _constant), 0.05)
    obs = _observations(space, 5)
    _same_as_predict(policy, obs)
    _same_as_predict(policy, np.ascontiguousarray(obs.transpose(0, 2, 3, 1)))  # channel-last


def test_unbatched_and_non_array_observations_fall_back_to_predict():
    policy = _randomised(ActorCriticPolicy(BOX_OBS, gym.spaces.Discrete(3), _constant))
    obs = _observations(BOX_OBS, 3)
    _same_as_predict(policy, obs[0])  # one observation: predict squeezes the batch axis
    _same_as_predict(policy, obs.tolist())
    _same_as_predict(policy, obs[::-1])  # a view with negative strides
    read_only = obs.copy()
    read_only.flags.writeable = False
    _same_as_predict(policy, read_only)
    _same_as_predict(policy, obs.astype(np.float64))


def test_logits_too_close_to_tell_apart_resolve_as_the_distribution_does():
    policy = ActorCriticPolicy(BOX_OBS, gym.spaces.Discrete(3), _constant)
    obs = _observations(BOX_OBS, 4)
    near = np.array([1050253723], dtype=np.int32).view(np.float32)[0]  # 0.30000004
    after = np.nextafter(near, np.float32(1.0))  # one float32 step above
    for bias in (
        [near, after, 0.0],  # the softmax rounds both to one probability: action 0, not 1
        [0.5, 0.5, 0.5],  # an exact tie: the first action
        [0.0, 2.0, 2.0],
        [1e4, np.nextafter(np.float32(1e4), np.float32(2e4)), 0.0],  # large logits
    ):
        with torch.no_grad():
            policy.action_net.weight.zero_()
            policy.action_net.bias.copy_(torch.tensor(bias, dtype=torch.float32))
        assert not lean_module._clear_modes(np.array([bias], dtype=np.float32))
        actions = _same_as_predict(policy, obs)
        if bias[0] == near:
            assert (actions == 0).all()  # where the argmax of the logits would say 1
    assert lean_module._clear_modes(np.array([[0.3, 0.31, 0.0]], dtype=np.float32))
    for bad in ([np.nan, 0.0, 1.0], [np.inf, 0.0, 0.0], [0.0, 1.0, -np.inf]):
        row = np.array([bad], dtype=np.float32)
        assert not lean_module._clear_modes(row)
        assert not lean_module._clear_modes(np.repeat(row, 40, axis=0))


def test_non_finite_logits_get_what_predict_makes_of_them():
    policy = ActorCriticPolicy(BOX_OBS, gym.spaces.Discrete(2), _constant)
    with torch.no_grad():
        policy.action_net.bias.fill_(float("nan"))
    obs = _observations(BOX_OBS, 2)
    with pytest.raises(ValueError) as from_predict:
        policy.predict(obs, deterministic=True)
    with pytest.raises(ValueError) as from_lean:
        predict_actions(policy, obs)
    assert str(from_lean.value) == str(from_predict.value)


class _DropoutExtractor(BaseFeaturesExtractor):
    """A features extractor whose output depends on the training mode."""

    def __init__(self, observation_space: gym.Space) -> None:
        super().__init__(observation_space, features_dim=16)
        self.net = nn.Sequential(nn.Linear(4, 16), nn.Dropout(0.5))

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.net(observations)


def test_a_policy_left_in_training_mode_is_switched_as_predict_switches_it():
    policy = _randomised(
        ActorCriticPolicy(
            BOX_OBS,
            gym.spaces.Discrete(4),
            _constant,
            features_extractor_class=_DropoutExtractor,
        )
    )
    obs = _observations(BOX_OBS, 64)
    policy.train(True)
    first = predict_actions(policy, obs)
    assert not policy.training and not policy.features_extractor.net[1].training
    policy.features_extractor.net[1].train(True)  # one submodule alone, as a user might
    np.testing.assert_array_equal(predict_actions(policy, obs), first)
    assert not policy.features_extractor.net[1].training
    _same_as_predict(policy, obs)


def test_new_weights_are_seen_and_the_cache_lets_policies_go():
    policy = _randomised(ActorCriticPolicy(BOX_OBS, gym.spaces.Discrete(4), _constant))
    obs = _observations(BOX_OBS, 64)
    predictor = lean_predictor(policy)
    before = _same_as_predict(policy, obs)
    other = _randomised(ActorCriticPolicy(BOX_OBS, gym.spaces.Discrete(4), _constant), seed=1)
    policy.load_state_dict(other.state_dict())
    assert lean_predictor(policy) is predictor
    after = _same_as_predict(policy, obs)
    assert (after != before).any()
    count = len(lean_module._PREDICTORS)
    del policy, other, predictor
    gc.collect()
    assert len(lean_module._PREDICTORS) < count


class _OwnPredict(ActorCriticPolicy):
    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        return np.zeros(len(observation), dtype=np.int64), state


class _OwnPredictStep(ActorCriticPolicy):
    def _predict(self, observation, deterministic=False):
        return super()._predict(observation, deterministic).flip(0)


def test_policies_with_their_own_predict_keep_it():
    assert lean_predictor(_OwnPredict(BOX_OBS, gym.spaces.Discrete(2), _constant)) is None
    spec = {"policy_class": ActorCriticPolicy, "kwargs": {}}
    mixture = MixturePolicy(BOX_OBS, gym.spaces.Discrete(2), _constant, [spec, spec])
    assert lean_predictor(mixture) is None
    assert lean_predictor(object()) is None
    own_step = _randomised(_OwnPredictStep(BOX_OBS, gym.spaces.Discrete(3), _constant))
    assert lean_predictor(own_step).mode == "_predict"  # its _predict runs, not the shortcut
    _same_as_predict(own_step, _observations(BOX_OBS, 32))


def test_stochastic_actions_are_predicts_samples():
    policy = _randomised(ActorCriticPolicy(BOX_OBS, gym.spaces.Discrete(4), _constant), 0.3)
    obs = _observations(BOX_OBS, 32)
    torch.manual_seed(5)
    expected, _ = policy.predict(obs, deterministic=False)
    torch.manual_seed(5)
    np.testing.assert_array_equal(predict_actions(policy, obs, deterministic=False), expected)


def test_evaluation_acts_through_the_lean_path_with_predicts_episodes(monkeypatch):
    import dagger_gym.trainers.loop.evaluation as evaluation

    env = gym.make("CartPole-v1")
    policy = _randomised(ActorCriticPolicy(env.observation_space, env.action_space, _constant), 0.5)
    switches = []
    original = ActorCriticPolicy.set_training_mode

    def counted(self, mode):
        switches.append(mode)
        return original(self, mode)

    # predict() switches the mode at every call; the lean path only while a module trains.
    monkeypatch.setattr(ActorCriticPolicy, "set_training_mode", counted)
    lean_runs = RoundEvaluator("CartPole-v1", {}, 5, None, 7).run_episodes(policy, None)
    assert switches == [False]  # the new policy's modules were in training mode
    monkeypatch.setattr(evaluation, "lean_predictor", lambda policy: None)
    for n_envs in (None, 1):
        runs = RoundEvaluator("CartPole-v1", {}, 5, n_envs, 7).run_episodes(policy, None)
        assert runs.rewards == lean_runs.rewards and runs.lengths == lean_runs.lengths
    assert len(switches) > max(lean_runs.lengths) and len(set(lean_runs.lengths)) > 1


def test_a_predict_set_on_the_instance_is_kept():
    policy = ActorCriticPolicy(BOX_OBS, gym.spaces.Discrete(2), _constant)
    policy.predict = lambda obs, state=None, episode_start=None, deterministic=False: (
        np.full(len(obs), 7),
        state,
    )
    assert lean_predictor(policy) is None
    np.testing.assert_array_equal(predict_actions(policy, _observations(BOX_OBS, 3)), [7, 7, 7])
