"""``dagger-gym train | eval | plot | list`` in a subprocess, as a user runs them."""

from __future__ import annotations

import csv
import subprocess
import sys

import numpy as np
import pytest
import yaml
from support import run_cli

from dagger_gym.trainers import ALGOS, ImitationAlgorithm, SysIDAlgorithm
from dagger_gym.trainers.ioc import IOCAlgorithm


def test_train_writes_the_whole_run_folder_then_eval_and_plot_read_it(tmp_path):
    result = run_cli(
        "train",
        "--algo",
        "dagger",
        "--env",
        "CartPole-v1",
        "--n-timesteps",
        "300",
        "--seed",
        "3",
        "--log-folder",
        str(tmp_path),
        "--hyperparams",
        "steps_per_round=100",
        "n_eval_episodes=2",
        "learner_kwargs={gradient_steps: 20}",
    )
    assert result.returncode == 0, result.stderr
    run = tmp_path / "dagger" / "CartPole-v1_1"
    for name in (
        "model.zip",
        "dataset.npz",
        "config.yml",
        "command.txt",
        "versions.yml",
        "progress.csv",
        "learning_curve.png",
    ):
        assert (run / name).is_file() and (run / name).stat().st_size > 0, name
    assert list(run.glob("events.out.tfevents.*"))
    config = yaml.safe_load((run / "config.yml").read_text())
    assert config["steps_per_round"] == 100 and config["seed"] == 3 and config["n_timesteps"] == 300
    assert "--n-timesteps 300" in (run / "command.txt").read_text()
    assert "stable-baselines3" in yaml.safe_load((run / "versions.yml").read_text())
    with open(run / "progress.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(float(r["dagger/round"])) for r in rows] == [1, 2, 3]
    assert (run / "learning_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    # --algo and --env come from the run folder's config.yml, as the README's `eval` shows.
    result = run_cli("eval", "--model", str(run), "--n-episodes", "2")
    assert result.returncode == 0, result.stderr
    assert "dagger on CartPole-v1: mean return" in result.stdout

    second = run_cli(
        "train",
        "--algo",
        "bc",
        "--env",
        "CartPole-v1",
        "--n-timesteps",
        "200",
        "--log-folder",
        str(tmp_path),
        "--hyperparams",
        "steps_per_round=100",
        "n_eval_episodes=2",
        "learner_kwargs={gradient_steps: 20}",
    )
    assert second.returncode == 0, second.stderr
    output = tmp_path / "both.png"
    result = run_cli(
        "plot", str(run), str(tmp_path / "bc" / "CartPole-v1_1"), "--output", str(output)
    )
    assert result.returncode == 0, result.stderr
    assert output.read_bytes()[:4] == b"\x89PNG"


def test_the_command_also_runs_as_python_m_dagger_gym_cli(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "dagger_gym.cli", "list"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("algorithms:")


def test_list_names_algorithms_and_every_shipped_expert():
    from dagger_gym.experts import shipped_experts

    result = run_cli("list")
    assert result.returncode == 0, result.stderr
    assert "dagger" in result.stdout and "bc" in result.stdout
    lines = result.stdout.splitlines()
    for env_id, description in shipped_experts().items():
        assert f"  {env_id}: {description}" in lines, env_id


def test_export_writes_a_minari_dataset(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    from dagger_gym.cli import main

    argv = [
        "train",
        "--algo",
        "bc",
        "--env",
        "CartPole-v1",
        "--n-timesteps",
        "60",
        "--verbose",
        "0",
    ]
    overrides = ["steps_per_round=30", "n_eval_episodes=1", "learner_kwargs={gradient_steps: 2}"]
    assert main([*argv, "--log-folder", str(tmp_path), "--hyperparams", *overrides]) == 0
    run = tmp_path / "bc" / "CartPole-v1_1"
    result = run_cli("export", str(run), "--format", "minari")
    assert result.returncode == 0, result.stderr
    assert "dagger_gym/CartPole-v1/bc-v0" in result.stdout

    import minari

    exported = minari.load_dataset("dagger_gym/CartPole-v1/bc-v0")
    assert exported.total_steps == 60 and exported.env_spec.id == "CartPole-v1"
    result = run_cli("export", str(run), "--dataset-id", "mine/cartpole-v2")
    assert result.returncode == 0, result.stderr
    assert minari.load_dataset("mine/cartpole-v2").total_steps == 60
    again = run_cli("export", str(run), "--dataset-id", "mine/cartpole-v2")  # exists already
    assert again.returncode == 2 and "Traceback" not in again.stderr, again.stderr
    assert "mine/cartpole-v2" in again.stderr


IMITATION = sorted(algo for algo in ALGOS if issubclass(ALGOS[algo], ImitationAlgorithm))
SYSID = sorted(algo for algo in ALGOS if issubclass(ALGOS[algo], SysIDAlgorithm))


@pytest.mark.parametrize("algo", IMITATION)
def test_every_trainer_is_reachable_from_the_cli(tmp_path, algo):
    from dagger_gym.cli import main

    overrides = ["n_eval_episodes=1", "learner_kwargs={gradient_steps: 5}", "steps_per_round=50"]
    if algo == "forward":
        overrides.append("steps_per_policy=250")
    argv = ["train", "--algo", algo, "--env", "CartPole-v1", "--n-timesteps", "100"]
    assert (
        main([*argv, "--log-folder", str(tmp_path), "--verbose", "0", "--hyperparams", *overrides])
        == 0
    )
    run = tmp_path / algo / "CartPole-v1_1"
    assert (run / "model.zip").exists() and (run / "dataset.npz").exists()
    loaded = ALGOS[algo].load(run / "model.zip")
    assert loaded.predict(np.zeros(4, dtype=np.float32))[0] in (0, 1)


IOC = sorted(algo for algo in ALGOS if issubclass(ALGOS[algo], IOCAlgorithm))


def test_every_algorithm_is_a_trainer_of_one_family():
    assert set(IMITATION) | set(SYSID) | set(IOC) | {"optimistic-sysid"} == set(ALGOS)


@pytest.mark.parametrize("algo", IOC)
def test_every_ioc_trainer_is_reachable_from_the_cli(tmp_path, algo):
    from dagger_gym.cli import main

    argv = ["train", "--algo", algo, "--env", "DaggerGym/Rover-v0", "--n-timesteps", "200"]
    overrides = ["n_demonstrations=10", "transitions_per_round=100", "env_kwargs={n_maps: 3}"]
    assert (
        main([*argv, "--log-folder", str(tmp_path), "--verbose", "0", "--hyperparams", *overrides])
        == 0
    )
    (model_file,) = (tmp_path / algo).rglob("model.zip")
    assert (model_file.parent / "dataset.npz").exists()
    loaded = ALGOS[algo].load(model_file, "DaggerGym/Rover-v0", env_kwargs={"n_maps": 3})
    assert loaded.num_timesteps == 200 and loaded.weights is not None


def test_optimistic_sysid_is_reachable_from_the_cli(tmp_path):
    from dagger_gym.cli import main

    argv = ["train", "--algo", "optimistic-sysid", "--env", "DaggerGym/RiverSwim-v0"]
    argv += ["--n-timesteps", "500", "--log-folder", str(tmp_path), "--verbose", "0"]
    assert main(argv) == 0
    (model_file,) = (tmp_path / "optimistic-sysid").rglob("model.zip")
    assert (model_file.parent / "dataset.npz").exists()
    assert (model_file.parent / "learning_curve.png").exists()
    loaded = ALGOS["optimistic-sysid"].load(model_file, "DaggerGym/RiverSwim-v0")
    assert loaded.num_timesteps == 500 and loaded.counts.sum() == 500


@pytest.mark.parametrize("algo", SYSID)
def test_every_system_identification_trainer_is_reachable_from_the_cli(tmp_path, algo):
    from dagger_gym.cli import main

    env_id = "DaggerGym/HelicopterHover-v0"
    argv = ["train", "--algo", algo, "--env", env_id, "--n-timesteps", "400"]
    overrides = ["n_eval_episodes=1", "transitions_per_round=200"]
    assert (
        main([*argv, "--log-folder", str(tmp_path), "--verbose", "0", "--hyperparams", *overrides])
        == 0
    )
    run = tmp_path / algo / f"{env_id.replace('/', '-')}_1"
    if not run.exists():  # the run folder's naming of ids with a slash
        run = next(path for path in (tmp_path / algo).rglob("model.zip")).parent
    assert (run / "model.zip").exists() and (run / "dataset.npz").exists()
    loaded = ALGOS[algo].load(run / "model.zip")
    action = loaded.predict(np.zeros(12))[0]
    assert action.shape == (4,) and np.all(np.abs(action) <= 1)
