"""Model zips load without unpickling anything; damaged or foreign zips fail with clear errors."""

from __future__ import annotations

import base64
import json
import pickle
import sys
import warnings
import zipfile
from pathlib import Path
from typing import Any

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import DQN, PPO
from stable_baselines3.common import base_class
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.utils import LinearSchedule

from dagger_gym.learners import ConvexFTL
from dagger_gym.trainers import BC, SEARN, AggreVaTe, DAgger, ForwardTraining, SMILe
from dagger_gym.trainers.files import serialization as serialization_module
from dagger_gym.trainers.files.safe_values import UnsafeValueError, decode_value, encode_value
from dagger_gym.trainers.files.serialization import (
    ModelFileError,
    SafeSerialization,
    sb3_loads_weights_only,
)


def safe(trainer: type) -> type:
    """The trainer with pickle-free save/load (itself, once its base lists the mixin)."""
    if issubclass(trainer, SafeSerialization):
        return trainer
    return type(trainer.__name__, (SafeSerialization, trainer), {"__module__": __name__})


SafeDAgger, SafeBC, SafeSMILe = safe(DAgger), safe(BC), safe(SMILe)
SafeSEARN, SafeForward, SafeAggreVaTe = safe(SEARN), safe(ForwardTraining), safe(AggreVaTe)

FAST = {"seed": 0, "n_eval_episodes": 0, "learner_kwargs": {"gradient_steps": 10}}
TRAINERS: dict[str, tuple[type, dict[str, Any], int]] = {
    "dagger": (SafeDAgger, {"beta_schedule": "exponential:0.5", "steps_per_round": 100}, 300),
    "dagger_linear": (SafeDAgger, {"policy": "LinearPolicy", "steps_per_round": 100}, 200),
    "bc": (SafeBC, {"steps_per_round": 100}, 200),
    "smile": (SafeSMILe, {"alpha": 0.5, "steps_per_round": 100}, 300),
    "searn": (SafeSEARN, {"alpha": 0.5, "cost_estimate": "expert", "steps_per_round": 100}, 300),
    "forward": (SafeForward, {"horizon": 20, "steps_per_policy": 10, "steps_per_round": 40}, 400),
    "aggrevate": (
        SafeAggreVaTe,
        {"steps_per_round": 100, "sample_probability": 0.1, "rollout_horizon": 5},
        200,
    ),
}


def train(trainer: type, kwargs: dict[str, Any], steps: int) -> Any:
    kwargs = dict(kwargs)
    policy = kwargs.pop("policy", "MlpPolicy")
    return trainer(policy, "CartPole-v1", **FAST, **kwargs).learn(steps)


@pytest.fixture(scope="module", params=sorted(TRAINERS))
def saved(request, tmp_path_factory) -> tuple[Any, Path]:
    trainer, kwargs, steps = TRAINERS[request.param]
    model = train(trainer, kwargs, steps)
    path = tmp_path_factory.mktemp(request.param) / "model.zip"
    model.save(path)
    return model, path


@pytest.fixture(scope="module")
def dagger_zip(tmp_path_factory) -> tuple[Any, Path]:
    model = train(*TRAINERS["dagger"])
    path = tmp_path_factory.mktemp("dagger") / "model.zip"
    model.save(path)
    return model, path


def assert_same_predictions(model: Any, loaded: Any) -> None:
    obs = np.random.default_rng(0).normal(size=(64, 4)).astype(np.float32)
    if hasattr(model.policy, "reseed"):  # a mixture draws its component at random
        model.policy.reseed(3)
        loaded.policy.reseed(3)
    for t in (0, 5, 15, 30):  # time steps, for the non-stationary policy
        state = (np.full(64, t),) if isinstance(model, ForwardTraining) else None
        np.testing.assert_array_equal(
            model.predict(obs, state=state, deterministic=True)[0],
            loaded.predict(obs, state=state, deterministic=True)[0],
        )


def rewrite_zip(path: Path, target: Path, **entries: bytes) -> Path:
    """Copy the zip at ``path`` to ``target`` with some entries replaced."""
    with zipfile.ZipFile(path) as source, zipfile.ZipFile(target, "w") as out:
        for info in source.infolist():
            out.writestr(info.filename, entries.get(info.filename, source.read(info)))
    return target


def read_entry(path: Path, entry: str) -> dict[str, Any]:
    with zipfile.ZipFile(path) as archive:
        return json.loads(archive.read(entry))


def with_description(path: Path, target: Path, description: dict[str, Any]) -> Path:
    return rewrite_zip(path, target, **{"dagger_gym.json": json.dumps(description).encode()})


class WriteMarker:
    """Unpickling this writes a marker file: the stand-in for a malicious payload."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self) -> tuple[Any, ...]:
        code = f"__import__('pathlib').Path({self.marker!r}).write_text('ran') and None"
        return (eval, (code,))


def with_payload(path: Path, target: Path, marker: Path, keys: list[str] | None = None) -> Path:
    """The zip with the payload pickled into the ``":serialized:"`` entries ``keys`` (all)."""
    data = read_entry(path, "data")
    payload = base64.b64encode(cloudpickle.dumps(WriteMarker(marker))).decode()
    for key, value in data.items():
        if isinstance(value, dict) and ":serialized:" in value and (keys is None or key in keys):
            value[":serialized:"] = payload
    return rewrite_zip(path, target, data=json.dumps(data).encode())


# ------------------------------------------------------------------------------ round trips
def test_every_trainer_round_trips(saved):
    model, path = saved
    loaded = type(model).load(path)
    assert type(loaded) is type(model)
    assert_same_predictions(model, loaded)
    assert loaded.observation_space == model.observation_space
    assert loaded.action_space == model.action_space
    assert loaded.policy_class is model.policy_class
    assert loaded.policy_kwargs == model.policy_kwargs
    assert loaded._round == model._round and loaded.num_timesteps == model.num_timesteps
    assert list(loaded.ep_info_buffer) == list(model.ep_info_buffer)
    assert loaded.lr_schedule(1.0) == pytest.approx(model.lr_schedule(1.0))
    assert loaded._last_obs is None  # runtime state: the next learn resets the env


def test_every_trainer_loads_with_all_unpickling_disabled(saved, monkeypatch):
    model, path = saved
    real_torch_load = torch.load

    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("something was unpickled")

    def weights_only_load(*args: Any, **kwargs: Any) -> Any:
        if kwargs.get("weights_only") is not True:
            raise AssertionError(f"torch.load without weights_only=True: {kwargs}")
        return real_torch_load(*args, **kwargs)

    for module, name in [(cloudpickle, "loads"), (cloudpickle, "load")] + [
        (pickle, name) for name in ("loads", "load", "Unpickler")
    ]:
        monkeypatch.setattr(module, name, refuse)
    monkeypatch.setattr(torch, "load", weights_only_load)
    loaded = type(model).load(path)
    monkeypatch.undo()
    assert_same_predictions(model, loaded)


def test_a_loaded_model_goes_on_learning(dagger_zip):
    model, path = dagger_zip
    loaded = SafeDAgger.load(path, env="CartPole-v1")
    loaded.learn(100, reset_num_timesteps=False)
    assert loaded.num_timesteps == model.num_timesteps + 100
    assert loaded.round_history[-1]["round"] == model._round + 1


def test_the_installed_sb3_reads_weights_with_weights_only():
    assert sb3_loads_weights_only()


def test_a_learner_object_and_a_linear_schedule_are_saved_without_pickle(tmp_path):
    model = SafeDAgger(
        "MlpPolicy",
        "CartPole-v1",
        learner=ConvexFTL(max_iter=5),
        learning_rate=LinearSchedule(1e-3, 1e-4, 0.5),
        steps_per_round=100,
        seed=0,
        n_eval_episodes=0,
    ).learn(100)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing unsafe to warn about
        model.save(tmp_path / "model")
    loaded = SafeDAgger.load(tmp_path / "model.zip")
    assert isinstance(loaded._learner_arg, ConvexFTL) and loaded._learner_arg.max_iter == 5
    assert isinstance(loaded.learning_rate, LinearSchedule)
    assert loaded.lr_schedule(0.0) == pytest.approx(1e-4)
    assert_same_predictions(model, loaded)


# ------------------------------------------------------------------------------ no code runs
def test_a_pickled_payload_never_runs(dagger_zip, tmp_path):
    model, path = dagger_zip
    marker = tmp_path / "marker"
    poisoned = with_payload(path, tmp_path / "poisoned.zip", marker)
    loaded = SafeDAgger.load(poisoned)
    assert not marker.exists()
    assert_same_predictions(model, loaded)
    assert loaded.observation_space == model.observation_space


def test_the_payload_is_live_when_pickle_is_trusted(dagger_zip, tmp_path):
    # The control of the test above: the same kind of payload does run through SB3's unpickling.
    _, path = dagger_zip
    marker = tmp_path / "marker"
    poisoned = with_payload(path, tmp_path / "poisoned.zip", marker, keys=["_last_obs"])
    SafeDAgger.load(poisoned, trust_pickle=True)
    assert marker.read_text() == "ran"


@pytest.mark.parametrize("sb3_checks_weights", [True, False])
def test_a_payload_in_the_weights_is_refused(dagger_zip, tmp_path, monkeypatch, sb3_checks_weights):
    _, path = dagger_zip
    marker = tmp_path / "marker"
    weights = tmp_path / "policy.pth"
    torch.save({"mlp.weight": WriteMarker(marker)}, weights)
    poisoned = rewrite_zip(path, tmp_path / "poisoned.zip", **{"policy.pth": weights.read_bytes()})
    if not sb3_checks_weights:  # an SB3 that would unpickle: our own check must come first
        monkeypatch.setattr(serialization_module, "sb3_loads_weights_only", lambda: False)
        monkeypatch.setattr(base_class, "load_from_zip_file", None)
    with pytest.raises(ModelFileError, match=r"policy\.pth holds more than tensors"):
        SafeDAgger.load(poisoned)
    assert not marker.exists()


def test_a_class_outside_the_allow_list_is_never_imported(dagger_zip, tmp_path):
    _, path = dagger_zip
    description = read_entry(path, "dagger_gym.json")
    for name in ("json.tool:main", "stable_baselines3.common.policies:th.load"):
        description["values"]["policy_class"] = {":class:": name}
        edited = with_description(path, tmp_path / "edited.zip", description)
        with pytest.raises(ModelFileError, match="not on the allow-list") as error:
            SafeDAgger.load(edited)
        assert name in str(error.value) and "trust_pickle=True" in str(error.value)
    assert "json.tool" not in sys.modules


# ------------------------------------------------------------------------------ bad files
@pytest.mark.parametrize(
    ("content", "what"),
    [(b"", "the file is empty"), (b"some text", "it is text"), (pickle.dumps({}), "pickle file")],
)
def test_a_file_that_is_not_a_zip(tmp_path, content, what):
    path = tmp_path / "model.zip"
    path.write_bytes(content)
    with pytest.raises(ModelFileError, match="is not a zip archive") as error:
        SafeDAgger.load(path)
    assert str(path) in str(error.value) and what in str(error.value)
    assert error.value.path == str(path)


def test_a_truncated_zip(dagger_zip, tmp_path):
    _, path = dagger_zip
    cut = tmp_path / "cut.zip"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(ModelFileError, match="truncated or damaged zip") as error:
        SafeDAgger.load(cut)
    assert str(cut) in str(error.value) and "Save the model again" in str(error.value)


def test_a_zip_with_a_damaged_entry(dagger_zip, tmp_path):
    _, path = dagger_zip
    raw = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo("policy.pth")
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    raw[start + info.compress_size // 2] ^= 0xFF
    damaged = tmp_path / "damaged.zip"
    damaged.write_bytes(bytes(raw))
    with pytest.raises(ModelFileError, match="damaged zip archive: its entry 'policy.pth'"):
        SafeDAgger.load(damaged)


def test_a_dataset_archive_is_not_a_model(tmp_path):
    path = tmp_path / "dataset.npz"
    np.savez(path, observations=np.zeros((2, 4)))
    with pytest.raises(ModelFileError, match=r"NumPy \.npz archive \(a dataset\?"):
        SafeDAgger.load(path)


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (
            lambda: PPO("MlpPolicy", "CartPole-v1", n_steps=64, batch_size=64),
            ["PPO (it has clip_range", "ActorCriticPolicy", "PPO.load(path)"],
        ),
        (
            lambda: DQN("MlpPolicy", "CartPole-v1", buffer_size=100),
            ["DQN (it has exploration_fraction", "DQNPolicy", "DQN.load(path)"],
        ),
    ],
)
def test_a_model_of_another_sb3_algorithm(tmp_path, make, words):
    path = tmp_path / "sb3.zip"
    make().save(path)
    with pytest.raises(ModelFileError, match="looks like a Stable-Baselines3 model") as error:
        SafeDAgger.load(path)
    for word in [str(path), *words, "DAgger.load(path, trust_pickle=True)"]:
        assert word in str(error.value)


def test_a_model_of_another_trainer(dagger_zip):
    _, path = dagger_zip
    with pytest.raises(ModelFileError) as error:
        SafeSEARN.load(path)
    message = str(error.value)
    assert str(path) in message and "holds a DAgger model" in message
    assert "not a SEARN" in message and "DAgger.load(...)" in message


def test_trainers_that_derive_from_each_other_do_not_read_each_others_files(dagger_zip):
    _, path = dagger_zip
    with pytest.raises(ModelFileError, match="holds a DAgger model"):
        SafeAggreVaTe.load(path)  # AggreVaTe is a DAgger subclass, but another algorithm


def test_a_users_subclass_reads_its_parents_files(dagger_zip):
    model, path = dagger_zip
    subclass = type("MyDAgger", (SafeDAgger,), {"__module__": __name__})
    assert_same_predictions(model, subclass.load(path))


def test_a_description_that_misses_a_pickled_key(dagger_zip, tmp_path):
    _, path = dagger_zip
    description = read_entry(path, "dagger_gym.json")
    del description["values"]["observation_space"]
    edited = with_description(path, tmp_path / "old.zip", description)
    with pytest.raises(ModelFileError, match="observation_space: the file's pickle-free") as error:
        SafeDAgger.load(edited)
    assert "older dagger-gym" in str(error.value) and "trust_pickle=True" in str(error.value)


def test_a_newer_file_format_asks_for_an_upgrade(dagger_zip, tmp_path):
    _, path = dagger_zip
    description = read_entry(path, "dagger_gym.json") | {"format": 99}
    edited = with_description(path, tmp_path / "new.zip", description)
    with pytest.raises(ModelFileError, match="upgrade dagger-gym"):
        SafeDAgger.load(edited)


def test_a_callable_learning_rate_needs_trust(tmp_path):
    model = SafeDAgger(
        "MlpPolicy", "CartPole-v1", learning_rate=lambda progress: 1e-3 * progress, **FAST
    )
    with pytest.warns(UserWarning, match="callable learning_rate cannot be saved pickle-free"):
        model.save(tmp_path / "model.zip")
    with pytest.raises(ModelFileError, match="callable learning_rate") as error:
        SafeDAgger.load(tmp_path / "model.zip")
    assert "trust_pickle=True" in str(error.value)
    loaded = SafeDAgger.load(tmp_path / "model.zip", trust_pickle=True)
    assert loaded.learning_rate(0.5) == pytest.approx(5e-4)


def test_an_sb3_style_zip_needs_trust_and_then_loads(dagger_zip, tmp_path):
    model, _ = dagger_zip
    path = tmp_path / "plain.zip"
    BaseAlgorithm.save(model, path)  # SB3's own save: no pickle-free description
    with pytest.raises(ModelFileError, match="saved without a pickle-free description") as error:
        SafeDAgger.load(path)
    assert str(path) in str(error.value) and "trust_pickle=True" in str(error.value)
    loaded = SafeDAgger.load(path, trust_pickle=True)
    assert_same_predictions(model, loaded)


# ------------------------------------------------------------------------------ the codec
@pytest.mark.parametrize(
    "space",
    [
        gym.spaces.Discrete(5, start=-2),
        gym.spaces.Box(np.array([-1.0, 0.0]), np.array([1.0, np.inf]), dtype=np.float64),
        gym.spaces.Box(0, 255, (8, 8, 3), dtype=np.uint8),
        gym.spaces.MultiDiscrete([3, 4], start=[1, 0]),
        gym.spaces.MultiBinary([2, 3]),
        gym.spaces.Dict(
            {
                "image": gym.spaces.Box(0, 255, (4, 4, 1), dtype=np.uint8),
                "rest": gym.spaces.Tuple([gym.spaces.Discrete(2), gym.spaces.MultiBinary(3)]),
            }
        ),
    ],
)
def test_spaces_round_trip_through_json(space):
    rebuilt = decode_value(json.loads(json.dumps(encode_value(space))))
    assert type(rebuilt) is type(space) and rebuilt == space
    assert rebuilt.dtype == space.dtype


def test_policy_kwargs_round_trip_with_their_types():
    kwargs = {
        "net_arch": [32, 32],
        "activation_fn": torch.nn.ReLU,
        "optimizer_class": torch.optim.SGD,
        "optimizer_kwargs": {"betas": (0.9, 0.99), "weight": np.float32(2.5)},
        ":odd key": np.arange(3, dtype=np.int16),
    }
    rebuilt = decode_value(json.loads(json.dumps(encode_value(kwargs))))
    assert rebuilt["activation_fn"] is torch.nn.ReLU
    assert rebuilt["optimizer_class"] is torch.optim.SGD
    assert rebuilt["optimizer_kwargs"]["betas"] == (0.9, 0.99)
    assert type(rebuilt["optimizer_kwargs"]["weight"]) is np.float32
    assert rebuilt[":odd key"].dtype == np.int16 and rebuilt[":odd key"].tolist() == [0, 1, 2]


class _OwnPolicy(torch.nn.Module):
    pass


@pytest.mark.parametrize(
    ("value", "why"),
    [(lambda x: x, "a function"), (_OwnPolicy, "not on the allow-list"), (object(), "an object")],
)
def test_values_that_only_pickle_can_hold_are_refused(value, why):
    with pytest.raises(UnsafeValueError, match=why):
        encode_value({"key": value})
