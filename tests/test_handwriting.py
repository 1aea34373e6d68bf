"""Tests of the OCR data loader, the synthetic data and ``DaggerGym/Handwriting-v0``."""

from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from support import real_ocr_data

import dagger_gym.envs  # noqa: F401  (registers DaggerGym/Handwriting-v0)
from dagger_gym.envs.handwriting import START, HandwritingEnv
from dagger_gym.envs.handwriting.corpus import (
    ENV_VAR,
    OCRData,
    default_ocr_path,
    load_ocr,
    save_ocr,
    synthetic_ocr,
)

REAL_DATA = real_ocr_data()
ENV_ID = "DaggerGym/Handwriting-v0"


@pytest.fixture(scope="module")
def data() -> OCRData:
    """Small synthetic data shared by the env tests."""
    return synthetic_ocr(n_words=60, seed=1)


def run(env: HandwritingEnv, actions: list[int], seed: int | None = None) -> list[np.ndarray]:
    """Reset (with ``seed``) and take ``actions``, resetting at word ends; all observations."""
    obs, _ = env.reset(seed=seed)
    seen = [obs]
    for action in actions:
        obs, _, terminated, _, _ = env.step(action)
        seen.append(obs)
        if terminated:
            obs, _ = env.reset()
            seen.append(obs)
    return seen


# --- data -----------------------------------------------------------------------------------


def test_synthetic_is_deterministic_and_in_format() -> None:
    a, b, c = synthetic_ocr(50, seed=3), synthetic_ocr(50, seed=3), synthetic_ocr(50, seed=4)
    for name in ("images", "labels", "word_lengths", "folds", "word_starts"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.images, c.images) or not np.array_equal(a.labels, c.labels)
    assert a.images.shape == (a.n_chars, 16, 8) and a.images.dtype == np.uint8
    assert set(np.unique(a.images)) <= {0, 1}
    assert a.labels.dtype == np.int64 and a.labels.max() < 26
    assert a.word_lengths.dtype == np.int64 and a.word_lengths.sum() == a.n_chars
    assert a.folds.dtype == np.int64 and set(a.folds.tolist()) == set(range(10))
    np.testing.assert_array_equal(a.word_starts, np.r_[0, np.cumsum(a.word_lengths)[:-1]])
    with pytest.raises(ValueError):
        a.images[0, 0, 0] = 1  # read-only


def test_select_folds(data: OCRData) -> None:
    test = data.select([9])
    assert test.n_words == int((data.folds == 9).sum()) and set(test.folds.tolist()) == {9}
    words = data.word_indices([9])
    assert [test.word_text(i) for i in range(test.n_words)] == [data.word_text(w) for w in words]
    with pytest.raises(ValueError, match="0..9"):
        data.word_indices([10])


def test_ocrdata_rejects_inconsistent_arrays(data: OCRData) -> None:
    with pytest.raises(ValueError, match="sum to"):
        OCRData(data.images, data.labels, data.word_lengths + 1, data.folds)
    with pytest.raises(ValueError, match="0..25"):
        OCRData(data.images, data.labels + 26, data.word_lengths, data.folds)


def test_missing_file_names_the_env_var(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv(ENV_VAR, raising=False)
    assert default_ocr_path() is None
    with pytest.raises(FileNotFoundError, match=ENV_VAR) as error:
        load_ocr()
    assert "Taskar" in str(error.value) and "letter.data" in str(error.value)
    with pytest.raises(FileNotFoundError, match=ENV_VAR):
        load_ocr(tmp_path / "absent.npz")
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "absent.npz"))
    with pytest.raises(FileNotFoundError, match=ENV_VAR):
        HandwritingEnv()


def test_wrong_shapes_and_keys(tmp_path: Path, data: OCRData) -> None:
    path = tmp_path / "bad.npz"
    pixels = np.packbits(data.images.reshape(data.n_chars, 128), axis=1)
    arrays = {
        "pixels": pixels,
        "labels": data.labels,
        "word_lengths": data.word_lengths,
        "folds": data.folds,
    }
    np.savez(path, **{**arrays, "pixels": pixels[:, :8]})
    with pytest.raises(ValueError, match="pixels.*DAGGER_GYM_OCR_DATA"):
        load_ocr(path)
    np.savez(path, **{**arrays, "labels": data.labels[:-1]})
    with pytest.raises(ValueError, match="labels"):
        load_ocr(path)
    np.savez(path, **{k: v for k, v in arrays.items() if k != "folds"})
    with pytest.raises(ValueError, match="folds"):
        load_ocr(path)
    path.write_bytes(b"not an archive")
    with pytest.raises(ValueError, match="npz"):
        load_ocr(path)


def test_checksum_of_tampered_copy(tmp_path: Path, data: OCRData) -> None:
    source = load_ocr(REAL_DATA) if REAL_DATA.is_file() else data
    labels = source.labels.copy()
    labels[0] = (labels[0] + 1) % 26
    tampered = OCRData(source.images, labels, source.word_lengths, source.folds)
    path = save_ocr(tampered, tmp_path / "ocr_letters.npz")
    with pytest.raises(ValueError, match="sha256.*verify_checksum=False"):
        load_ocr(path)
    loaded = load_ocr(tmp_path, verify_checksum=False)  # a folder holding ocr_letters.npz
    np.testing.assert_array_equal(loaded.labels, labels)
    np.testing.assert_array_equal(loaded.images, source.images)


@pytest.mark.skipif(not REAL_DATA.is_file(), reason=f"{REAL_DATA} is absent")
def test_real_data(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(ENV_VAR, str(REAL_DATA))
    real = load_ocr()
    assert real.n_words == 6877 and real.n_chars == 52152
    assert real.images.shape == (52152, 16, 8) and set(real.folds.tolist()) == set(range(10))
    env = HandwritingEnv(folds=[9], word_order="sequential")
    assert env.n_words == int((real.folds == 9).sum())


# --- env ------------------------------------------------------------------------------------


def test_env_checkers(data: OCRData) -> None:
    env = gym.make(ENV_ID, data=data, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checkers have no advice for this env
        gym_check_env(env.unwrapped, skip_render_check=False)
        sb3_check_env(HandwritingEnv(data=data, history=2), warn=False)
    frame = env.unwrapped.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.close()


def test_synthetic_flag_and_argument_checks(data: OCRData) -> None:
    env = gym.make(ENV_ID, synthetic=True)
    assert env.unwrapped.data.n_words == 200
    with pytest.raises(ValueError, match="at most one"):
        HandwritingEnv(data=data, synthetic=True)
    with pytest.raises(ValueError, match="word_order"):
        HandwritingEnv(data=data, word_order="random")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="history"):
        HandwritingEnv(data=data, history=-1)
    with pytest.raises(ValueError, match="no word"):
        HandwritingEnv(data=synthetic_ocr(n_words=3), folds=[9])


def test_observation_sizes(data: OCRData) -> None:
    for kwargs, size in (
        ({"history": 0}, 128),
        ({"structure": False}, 128),
        ({}, 128 + 27),
        ({"history": 3}, 128 + 81),
    ):
        env = HandwritingEnv(data=data, **kwargs)
        obs, _ = env.reset(seed=0)
        assert env.observation_space.shape == (size,) and obs.shape == (size,)
        assert obs.dtype == np.float32 and env.observation_space.contains(obs)


def test_seeded_determinism(data: OCRData) -> None:
    actions = np.random.default_rng(0).integers(26, size=80).tolist()
    first = run(HandwritingEnv(data=data, history=2), actions, seed=7)
    second = run(HandwritingEnv(data=data, history=2), actions, seed=7)
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)


def test_history_holds_own_predictions(data: OCRData) -> None:
    env = HandwritingEnv(data=data, history=3)
    obs, info = env.reset(seed=0, options={"word_index": int(np.argmax(data.word_lengths))})
    history = obs[128:].reshape(3, 27)
    assert (history.argmax(axis=1) == START).all() and history.sum() == 3
    wrong = (info["correct_letter"] + 1) % 26
    obs, reward, _, _, info = env.step(wrong)
    assert reward == 0.0 and info["cost"] == 1.0
    history = obs[128:].reshape(3, 27)
    assert history[0].argmax() == wrong and history[0].sum() == 1
    assert history[1].argmax() == START and history[2].argmax() == START
    right = info["correct_letter"]
    obs, reward, *_ = env.step(right)
    history = obs[128:].reshape(3, 27)
    assert reward == 1.0 and history[0].argmax() == right and history[1].argmax() == wrong


def test_expert_scores_every_letter_of_a_fold(data: OCRData) -> None:
    env = HandwritingEnv(data=data, folds=[9], word_order="sequential")
    total_weight, total_correct, texts = 0.0, 0.0, []
    for _ in range(env.n_words):
        _, info = env.reset()
        texts.append(data.word_text(info["word_index"]))
        terminated = False
        while not terminated:
            assert env.expert_action() == info["correct_letter"]
            _, reward, terminated, truncated, info = env.step(env.expert_action())
            assert reward == 1.0 and info["cost"] == 0.0 and not truncated
        metrics = info["task_metrics"]
        assert metrics["char_accuracy"] == 1.0 and info["word_accuracy"] == 1.0
        total_weight += metrics["weight"]
        total_correct += metrics["char_accuracy"] * metrics["weight"]
    assert texts == [data.word_text(w) for w in data.word_indices([9])]  # each word once
    assert total_weight == data.select([9]).n_chars and total_correct == total_weight


def test_task_metrics_weight_by_length(data: OCRData) -> None:
    env = HandwritingEnv(data=data)
    _, info = env.reset(seed=0)
    length = int(data.word_lengths[info["word_index"]])
    for _ in range(length):
        obs, _, terminated, _, info = env.step((info["correct_letter"] + 1) % 26)
    assert terminated and info["task_metrics"] == {"char_accuracy": 0.0, "weight": length}
    assert info["word_accuracy"] == 0.0
    last = data.labels[data.word_starts[env._word] + length - 1]
    assert info["correct_letter"] == last == env.expert_action()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset()
    with pytest.raises(ValueError, match="0..25"):
        env.step(26)


def test_clone_and_restore(data: OCRData) -> None:
    env = HandwritingEnv(data=data, history=2)
    env.reset(seed=5)
    for _ in range(2):
        env.step(3)
    state = env.get_state()
    frozen = repr(state)
    actions = np.random.default_rng(1).integers(26, size=30).tolist()
    later = run_from_here(env, actions)
    assert repr(state) == frozen  # the snapshot is independent of later steps
    env.set_state(state)
    np.testing.assert_array_equal(env._observation(), later[0])
    assert all(
        np.array_equal(a, b) for a, b in zip(run_from_here(env, actions), later, strict=True)
    )
    other = HandwritingEnv(data=data, history=2)  # a fresh env built the same way
    other.set_state(state)
    assert all(
        np.array_equal(a, b) for a, b in zip(run_from_here(other, actions), later, strict=True)
    )
    with pytest.raises(ValueError, match="does not fit"):
        HandwritingEnv(data=data, folds=[0]).set_state(state)


def run_from_here(env: HandwritingEnv, actions: list[int]) -> list[np.ndarray]:
    """The current observation, then those after each action (resetting at word ends)."""
    seen = [env._observation()]
    for action in actions:
        obs, _, terminated, _, _ = env.step(action)
        seen.append(obs)
        if terminated:
            seen.append(env.reset()[0])
    return seen


def test_sequential_clone_keeps_cursor(data: OCRData) -> None:
    env = HandwritingEnv(data=data, word_order="sequential")
    first = env.reset()[1]["word_index"]
    state = env.get_state()
    following = [env.reset()[1]["word_index"] for _ in range(3)]
    env.set_state(state)
    assert [env.reset()[1]["word_index"] for _ in range(3)] == following
    assert env.reset(seed=0)[1]["word_index"] == first  # reseeding restarts the pass


def test_a_missing_file_named_by_the_variable_says_it_came_from_the_variable(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "absent.npz"))
    with pytest.raises(FileNotFoundError, match=f"from the environment variable {ENV_VAR}"):
        gym.make("DaggerGym/Handwriting-v0")
