"""Resume that always works and never writes elsewhere (issue 7, item 2)."""

from __future__ import annotations

import shutil

import gymnasium as gym
import numpy as np
import pytest

from dagger_gym.data import AggregatedDataset
from dagger_gym.trainers import (
    BC,
    SEARN,
    AggreVaTe,
    DAgger,
    ForwardTraining,
    SMILe,
)
from dagger_gym.trainers.files.checkpoint import NothingToResumeError

SMALL = {"steps_per_round": 100, "n_eval_episodes": 0, "seed": 0}
TRAINERS = {
    DAgger: {},
    BC: {},
    SMILe: {},
    SEARN: {"rollout_fraction": 0.05, "rollout_horizon": 3},
    ForwardTraining: {"horizon": 80, "steps_per_policy": 10},
    AggreVaTe: {"rollout_horizon": 3, "sample_probability": 0.05},
}


def _run(cls, folder, **kwargs):
    model = cls(
        "MlpPolicy",
        "CartPole-v1",
        checkpoint_dir=folder,
        learner_kwargs={"gradient_steps": 5},
        **SMALL,
        **TRAINERS[cls],
        **kwargs,
    )
    return model.learn(200)


@pytest.mark.parametrize("cls", list(TRAINERS), ids=lambda c: c.__name__)
def test_every_trainer_resumes_with_a_plain_env(cls, tmp_path):
    _run(cls, tmp_path / "run")
    resumed = cls.resume(tmp_path / "run", gym.make("CartPole-v1"))
    labels_before = len(resumed.dataset)
    assert resumed._round == 2 and labels_before > 0
    resumed.learn(100, reset_num_timesteps=False)
    assert resumed._round == 3
    assert len(resumed.dataset) > labels_before or cls is ForwardTraining


@pytest.mark.parametrize("cls", [DAgger, SEARN], ids=lambda c: c.__name__)
def test_resume_takes_an_env_id(cls, tmp_path):
    _run(cls, tmp_path / "run")
    resumed = cls.resume(tmp_path / "run", "CartPole-v1")
    resumed.learn(100, reset_num_timesteps=False)  # 100 more steps: SB3's semantics
    assert resumed._round == 3
    assert set(np.unique(resumed.dataset.rounds)) == {1, 2, 3}


def test_learn_without_env_names_env(tmp_path):
    _run(DAgger, tmp_path / "run")
    model = DAgger.load(tmp_path / "run" / "model.zip")
    assert model.predict(np.zeros(4, dtype=np.float32))[0] in (0, 1)
    with pytest.raises(ValueError, match=r"loaded without one.*env="):
        model.learn(100)


def test_a_moved_folder_resumes_into_itself(tmp_path):
    _run(DAgger, tmp_path / "original")
    shutil.copytree(tmp_path / "original", tmp_path / "copy")
    before = (tmp_path / "original" / "dataset.npz").read_bytes()
    resumed = DAgger.resume(tmp_path / "copy", "CartPole-v1")
    resumed.learn(100, reset_num_timesteps=False)
    assert (tmp_path / "original" / "dataset.npz").read_bytes() == before
    copied = AggregatedDataset.load(tmp_path / "copy" / "dataset.npz")
    assert copied.n_rounds == 3


def test_resume_can_redirect_the_checkpoints(tmp_path):
    _run(DAgger, tmp_path / "run")
    before = (tmp_path / "run" / "dataset.npz").read_bytes()
    resumed = DAgger.resume(tmp_path / "run", "CartPole-v1", checkpoint_dir=tmp_path / "other")
    resumed.learn(100, reset_num_timesteps=False)
    assert (tmp_path / "run" / "dataset.npz").read_bytes() == before
    assert AggregatedDataset.load(tmp_path / "other" / "dataset.npz").n_rounds == 3
    assert DAgger.resume(tmp_path / "other", "CartPole-v1")._round == 3


def test_load_writes_no_checkpoints_unless_asked(tmp_path):
    _run(DAgger, tmp_path / "run")
    before = (tmp_path / "run" / "dataset.npz").read_bytes()
    model = DAgger.load(tmp_path / "run" / "model.zip", env="CartPole-v1")
    assert model.checkpoint_dir is None
    model.learn(100)
    assert (tmp_path / "run" / "dataset.npz").read_bytes() == before


def test_a_run_killed_in_its_first_checkpoint_says_there_is_nothing_to_resume(tmp_path):
    _run(DAgger, tmp_path / "run")
    (tmp_path / "run" / "model.zip").unlink()  # killed between the dataset and the model
    (tmp_path / "run" / ".model.x1.tmp.zip").write_bytes(b"PK\x03")  # a writer's leftover
    with pytest.raises(NothingToResumeError, match=r"Nothing to resume.*no model\.zip"):
        DAgger.resume(tmp_path / "run", "CartPole-v1")
    with pytest.raises(NothingToResumeError, match="not a folder"):
        DAgger.resume(tmp_path / "missing", "CartPole-v1")


def test_resume_removes_stale_temporaries(tmp_path):
    _run(DAgger, tmp_path / "run")
    stale = tmp_path / "run" / ".model.abc.tmp.zip"
    stale.write_bytes(b"partial")
    DAgger.resume(tmp_path / "run", "CartPole-v1")
    assert not stale.exists()


def test_a_resumed_run_numbers_episodes_after_the_saved_ones(tmp_path):
    _run(DAgger, tmp_path / "run")
    resumed = DAgger.resume(tmp_path / "run", "CartPole-v1")
    last = int(resumed.dataset.episodes.max())
    resumed.learn(100, reset_num_timesteps=False)
    new = resumed.dataset.episodes[resumed.dataset.rounds == 3]
    assert new.min() > last


def test_a_dataset_of_another_task_is_refused_at_load_dataset(tmp_path):
    other = DAgger("MlpPolicy", "Pendulum-v1", **SMALL)
    other.learn(100)
    other.save_dataset(tmp_path / "pendulum")
    model = DAgger("MlpPolicy", "CartPole-v1", **SMALL)
    with pytest.raises(ValueError, match=r"(?s)pendulum.*Box.*Discrete|Discrete.*Box"):
        model.load_dataset(tmp_path / "pendulum.npz")
    searn = SEARN("MlpPolicy", "CartPole-v1", cost_estimate="expert", **SMALL)
    searn.learn(100)
    searn.save_dataset(tmp_path / "costs")
    with pytest.raises(ValueError, match="cost"):
        model.load_dataset(tmp_path / "costs.npz")
