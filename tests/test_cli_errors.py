"""Mistakes on the ``dagger-gym`` command line: one line on stderr, exit code 2, no traceback."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from support import run_cli

from dagger_gym.cli import main

ROOT = Path(__file__).resolve().parents[1]


def assert_usage_error(result, *fragments: str) -> str:
    """The command failed as argparse fails: exit 2, one error line naming ``fragments``."""
    assert result.returncode == 2, (result.returncode, result.stdout, result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    errors = [line for line in result.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1, result.stderr
    for fragment in fragments:
        assert fragment in errors[0], (fragment, errors[0])
    return errors[0]


def error_in_process(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    """``main(args)`` fails with exit code 2 and one error line, returned (no process started)."""
    try:
        code = main(list(args))
    except SystemExit as error:  # argparse's own errors
        code = int(error.code or 0)
    stderr = capsys.readouterr().err
    errors = [line for line in stderr.splitlines() if "error:" in line]
    assert code == 2 and len(errors) == 1, (code, stderr)
    return errors[0]


def train(*extra: str, tmp_path: Path) -> list[str]:
    return [
        "train",
        "--algo",
        "dagger",
        "--env",
        "CartPole-v1",
        "--log-folder",
        str(tmp_path),
        *extra,
    ]


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One tiny DAgger run on CartPole (100 labels), shared by the tests that need a model."""
    folder = tmp_path_factory.mktemp("logs")
    argv = train("--n-timesteps", "100", "--verbose", "0", tmp_path=folder)
    overrides = ["steps_per_round=50", "n_eval_episodes=1", "learner_kwargs={gradient_steps: 5}"]
    assert main([*argv, "--hyperparams", *overrides]) == 0
    return folder / "dagger" / "CartPole-v1_1"


def without_modules(
    modules: tuple[str, ...], code: str, cwd: Path
) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a new Python where importing ``modules`` fails, as without the extra."""
    blocker = f"import sys\nfor name in {modules!r}:\n    sys.modules[name] = None\n"
    return subprocess.run(
        [sys.executable, "-c", blocker + code],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
        env={**os.environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"},
    )


def cli_without(
    modules: tuple[str, ...], *args: str, cwd: Path
) -> subprocess.CompletedProcess[str]:
    """``dagger-gym ARGS`` in a Python where importing ``modules`` fails."""
    code = f"from dagger_gym.cli import main\nraise SystemExit(main({list(args)!r}))\n"
    return without_modules(modules, code, cwd)


def fake_run(folder: Path, algo: str = "dagger", env: str = "CartPole-v1") -> Path:
    folder.mkdir(parents=True)
    (folder / "config.yml").write_text(yaml.safe_dump({"algo": algo, "env": env, "seed": 0}))
    return folder


# --- train -----------------------------------------------------------------------------------


def test_bad_hyperparameter_value_in_a_subprocess(tmp_path: Path) -> None:
    result = run_cli(*train("--hyperparams", "steps_per_round=abc", tmp_path=tmp_path))
    assert_usage_error(result, "dagger-gym train: error:", "steps_per_round='abc'", "int")
    assert not (tmp_path / "dagger").exists()  # nothing half-written


@pytest.mark.parametrize(
    ("override", "fragments"),
    [
        ("return_best=maybe", ("return_best='maybe'", "bool")),
        ("learning_rate=fast", ("learning_rate='fast'", "float")),
        ("foo", ("key=value", "'foo'")),
        ("=3", ("key=value", "steps_per_round=3")),
        ("steps_per_round", ("key=value", "'steps_per_round'", "steps_per_round=VALUE")),
        ("learner_kwargs={gradient_steps: 5", ("learner_kwargs", "not valid YAML")),
        ("seed=3", ("'seed'", "--seed")),
        ("n_timesteps=100", ("'n_timesteps'", "--n-timesteps")),
        ("env=Pendulum-v1", ("'env'", "--env")),
        ("stepz_per_round=10", ("'stepz_per_round'", "Did you mean 'steps_per_round'?")),
        ("rolout_steps=10", ("Did you mean 'steps_per_round' (formerly 'rollout_steps')?",)),
    ],
)
def test_bad_hyperparameters(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, override: str, fragments: tuple[str, ...]
) -> None:
    line = error_in_process(capsys, *train("--hyperparams", override, tmp_path=tmp_path))
    assert line.startswith("dagger-gym train: error:")
    for fragment in fragments:
        assert fragment in line
    assert "rollout_steps" not in line or "rolout" in override  # the old name is not the hint
    assert not (tmp_path / "dagger").exists()


def test_a_value_given_after_a_space_is_shown_with_its_equals_sign(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    line = error_in_process(
        capsys, *train("--hyperparams", "steps_per_round", "500", tmp_path=tmp_path)
    )
    assert "write steps_per_round=500" in line and "rollout_steps" not in line


def test_an_unknown_policy_is_one_line_naming_the_closest(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    line = error_in_process(capsys, *train("--hyperparams", "policy=mlp", tmp_path=tmp_path))
    assert "policy='mlp'" in line and "Did you mean 'MlpPolicy'?" in line
    assert not (tmp_path / "dagger").exists()


@pytest.mark.parametrize(
    "flag", [("--num-workers", "2"), ("--envs-per-worker", "2"), ("--ray-address", "auto")]
)
def test_ray_flags_without_collector_ray_are_refused(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, flag: tuple[str, str]
) -> None:
    line = error_in_process(capsys, *train(*flag, tmp_path=tmp_path))
    assert f"{flag[0]} {flag[1]}" in line and "collects locally" in line
    assert "pass --collector ray" in line and f"drop {flag[0]}" in line
    assert not (tmp_path / "dagger").exists()


def test_collector_ray_without_ray_names_the_extra(tmp_path: Path) -> None:
    result = cli_without(("ray",), *train("--collector", "ray", tmp_path=tmp_path), cwd=tmp_path)
    assert_usage_error(result, "--collector ray", 'pip install "dagger-gym[ray]"')
    assert not (tmp_path / "dagger").exists()


def test_a_ray_address_where_nothing_answers_is_one_line(tmp_path: Path) -> None:
    result = run_cli(
        *train("--collector", "ray", "--ray-address", "127.0.0.1:1", tmp_path=tmp_path)
    )
    assert_usage_error(result, "No Ray cluster answers at", "127.0.0.1:1", "ray start --head")
    assert not (tmp_path / "dagger").exists()


def test_a_log_folder_that_is_a_file_is_refused(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    afile = tmp_path / "notes.txt"
    afile.write_text("mine\n")
    for folder in (afile, afile / "logs"):
        argv = ["train", "--algo", "dagger", "--env", "CartPole-v1", "--log-folder", str(folder)]
        line = error_in_process(capsys, *argv)
        assert str(folder) in line and "is a file" in line and "pass a folder" in line
    assert afile.read_text() == "mine\n"


def test_a_conf_file_that_is_not_yaml_names_the_file_and_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    evil = tmp_path / "evil.yml"
    evil.write_text('CartPole-v1:\n  policy: !!python/object/apply:os.system ["echo hi"]\n')
    line = error_in_process(capsys, *train("--conf", str(evil), tmp_path=tmp_path))
    assert str(evil) in line and "line 2" in line and "python/object/apply:os.system" in line
    assert "safe_load" in line
    broken = tmp_path / "broken.yml"
    broken.write_text("CartPole-v1:\n  steps_per_round: [100\n  n_timesteps: 200\n")
    line = error_in_process(capsys, *train("--conf", str(broken), tmp_path=tmp_path))
    assert str(broken) in line and "line 3" in line and "expected ',' or ']'" in line
    assert not (tmp_path / "dagger").exists()


@pytest.mark.parametrize(
    ("algo", "fragments"),
    [
        ("dagger-sysid", ("not a control task", "DaggerGym/HelicopterHover-v0")),
        ("optimistic-sysid", ("not a finite MDP", "DaggerGym/RiverSwim-v0")),
    ],
)
def test_model_based_trainers_name_the_tasks_they_learn(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, algo: str, fragments: tuple[str, ...]
) -> None:
    argv = ["train", "--algo", algo, "--env", "CartPole-v1", "--log-folder", str(tmp_path)]
    line = error_in_process(capsys, *argv)
    assert line.startswith(f"dagger-gym train: error: CartPole-v1 is {fragments[0][:3]}")
    for fragment in fragments:
        assert fragment in line
    assert "expert=None" not in line and "CartPoleExpert" not in line
    assert not (tmp_path / algo).exists()


def test_training_without_evaluation_is_saved_and_plot_names_the_columns(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    argv = train("--n-timesteps", "60", "--verbose", "0", tmp_path=tmp_path)
    settings = ["n_eval_episodes=0", "steps_per_round=30", "learner_kwargs={gradient_steps: 2}"]
    assert main([*argv, "--hyperparams", *settings]) == 0
    out = capsys.readouterr().out
    run = tmp_path / "dagger" / "CartPole-v1_1"
    assert (run / "model.zip").is_file() and (run / "dataset.npz").is_file()
    assert not (run / "learning_curve.png").exists() and "No learning_curve.png" in out
    line = error_in_process(capsys, "plot", str(run), "--output", str(tmp_path / "c.png"))
    assert "no column 'eval/mean_reward'" in line and "n_eval_episodes=0" in line
    assert "--metric" in line and "dagger/train_loss" in line
    assert main(["plot", str(run), "--metric", "dagger/train_loss", "--output", str(tmp_path)]) == 0
    assert (tmp_path / "learning_curves.png").is_file()


def test_constructor_refusal_names_the_key(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    line = error_in_process(
        capsys, *train("--hyperparams", "steps_per_round=-5", tmp_path=tmp_path)
    )
    for fragment in ("steps_per_round=-5", "DAgger", "at least 1", "dagger on CartPole-v1"):
        assert fragment in line
    line = error_in_process(capsys, *train("--hyperparams", "learner=foo", tmp_path=tmp_path))
    assert "learner='foo'" in line and "warm_ftl" in line
    assert not (tmp_path / "dagger").exists()


def test_n_timesteps_must_be_positive(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    line = error_in_process(capsys, *train("--n-timesteps", "0", tmp_path=tmp_path))
    assert "--n-timesteps" in line and "at least 1, got 0" in line
    for steps in ("-100", "ten"):
        line = error_in_process(capsys, *train("--n-timesteps", steps, tmp_path=tmp_path))
        assert "argument --n-timesteps" in line and steps in line


def test_unknown_names_offer_the_closest(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    result = run_cli("train", "--algo", "dager", "--env", "CartPole-v1", "--log-folder", "logs")
    assert_usage_error(result, "'dager'", "Did you mean 'dagger'?")
    line = error_in_process(capsys, "train", "--algo", "dagger", "--env", "CartPol-v1")
    assert "'CartPol-v1'" in line and "Did you mean 'CartPole-v1'" in line


def test_missing_ocr_data_says_how_to_get_it(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("DAGGER_GYM_OCR_DATA", str(tmp_path / "absent.npz"))
    result = run_cli("train", "--algo", "dagger", "--env", "DaggerGym/Handwriting-v0")
    assert_usage_error(
        result, "Taskar", "letter.data", "dagger-gym data ocr letter.data -o ocr_letters.npz"
    )


def test_make_run_is_a_library_function_with_library_errors(tmp_path: Path) -> None:
    from dagger_gym.runs import RunError, make_run, next_run_dir, read_run_config, write_run_files

    with pytest.raises(RunError, match="Did you mean 'dagger'"):
        make_run("dager", "CartPole-v1")
    with pytest.raises(RunError, match="n_timesteps of dagger on CartPole-v1 must be"):
        make_run("dagger", "CartPole-v1", overrides={"n_timesteps": 0})
    run_dir = next_run_dir(tmp_path, "dagger", "DaggerGym/Handwriting-v0", "mlp")
    assert run_dir == tmp_path / "dagger" / "DaggerGym-Handwriting-v0@mlp_1"
    write_run_files(
        run_dir, {"algo": "dagger", "env": "X-v0"}, ["dagger-gym", "train", "--seed", "1"]
    )
    assert read_run_config(run_dir) == {"algo": "dagger", "env": "X-v0"}
    assert (run_dir / "command.txt").read_text() == "dagger-gym train --seed 1\n"
    assert next_run_dir(tmp_path, "dagger", "DaggerGym/Handwriting-v0", "mlp").name.endswith("_2")


# --- eval ------------------------------------------------------------------------------------


def test_eval_refuses_zero_episodes(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    run = fake_run(tmp_path / "run")
    line = error_in_process(
        capsys, "eval", "--algo", "dagger", "--env", "CartPole-v1", "--model", str(run),
        "--n-episodes", "0",
    )  # fmt: skip
    assert "--n-episodes" in line and "at least 1" in line


def test_eval_names_what_the_run_was_trained_with(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    run = fake_run(tmp_path / "run", algo="dagger", env="CartPole-v1")
    result = run_cli("eval", "--algo", "bc", "--env", "CartPole-v1", "--model", str(run))
    assert_usage_error(result, str(run), "--algo dagger --env CartPole-v1", "not --algo bc")
    line = error_in_process(
        capsys, "eval", "--algo", "dagger", "--env", "Pendulum-v1", "--model", str(run)
    )
    assert "--algo dagger --env CartPole-v1" in line and "not --env Pendulum-v1" in line
    # A folder without config.yml: its command.txt says how it was trained.
    (run / "config.yml").unlink()
    (run / "command.txt").write_text("dagger-gym train --algo smile --env Acrobot-v1 --seed 1\n")
    line = error_in_process(
        capsys, "eval", "--algo", "dagger", "--env", "CartPole-v1", "--model", str(run)
    )
    assert "--algo smile --env Acrobot-v1" in line and "not --algo dagger --env CartPole-v1" in line


def test_eval_reads_algo_and_env_from_the_run_folder(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, trained_run: Path
) -> None:
    assert main(["eval", "--model", str(trained_run), "--n-episodes", "1"]) == 0
    assert "dagger on CartPole-v1: mean return" in capsys.readouterr().out
    assert main(["eval", "--model", str(trained_run / "model.zip"), "--n-episodes", "1"]) == 0
    bare = tmp_path / "model.zip"
    shutil.copy(trained_run / "model.zip", bare)
    line = error_in_process(capsys, "eval", "--model", str(bare))
    assert "pass --algo and --env" in line
    line = error_in_process(capsys, "eval", "--model", str(bare), "--algo", "dagger")
    assert "pass --env" in line and "--algo and" not in line
    line = error_in_process(capsys, "eval", "--model", str(tmp_path / "nothing"))
    assert "no run folder or model at" in line


def test_eval_of_a_run_whose_config_is_damaged(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    run = fake_run(tmp_path / "run")
    (run / "config.yml").write_text("algo: dagger\nenv: [CartPole-v1\n")
    line = error_in_process(capsys, "eval", "--model", str(run))
    assert f"cannot read {run / 'config.yml'}" in line and "line 3" in line


def test_eval_of_a_folder_without_model(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    run = fake_run(tmp_path / "run")
    line = error_in_process(
        capsys, "eval", "--algo", "dagger", "--env", "CartPole-v1", "--model", str(run)
    )
    assert "no model at" in line and str(run / "model.zip") in line


def test_eval_of_a_damaged_model(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, trained_run: Path
) -> None:
    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    model = run / "model.zip"
    intact = model.read_bytes()
    model.write_bytes(b"not a zip at all")
    result = run_cli("eval", "--algo", "dagger", "--env", "CartPole-v1", "--model", str(run))
    assert_usage_error(result, "cannot load the model", str(model))
    model.write_bytes(intact[: len(intact) // 2])
    line = error_in_process(
        capsys, "eval", "--algo", "dagger", "--env", "CartPole-v1", "--model", str(run)
    )
    assert "cannot load the model" in line and str(model) in line


def test_eval_of_a_bare_model_on_another_task(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, trained_run: Path
) -> None:
    model = tmp_path / "model.zip"
    shutil.copy(trained_run / "model.zip", model)
    line = error_in_process(
        capsys, "eval", "--algo", "dagger", "--env", "Pendulum-v1", "--model", str(model)
    )
    assert "shape (4,)" in line and "(3,)" in line and "Pendulum-v1" in line


# --- plot, export, data ----------------------------------------------------------------------


def test_plot_needs_one_name_per_run(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, trained_run: Path
) -> None:
    output = tmp_path / "curves.png"
    line = error_in_process(
        capsys, "plot", str(trained_run), str(trained_run), "--names", "only-one",
        "--output", str(output),
    )  # fmt: skip
    assert "1 name(s) for 2 run(s)" in line
    assert not output.exists()


def test_plot_output_with_an_extension_matplotlib_cannot_write(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, trained_run: Path
) -> None:
    output = tmp_path / "curve.xyz"
    line = error_in_process(capsys, "plot", str(trained_run), "--output", str(output))
    assert "'.xyz'" in line and ".png" in line and ".pdf" in line and ".svg" in line
    assert not output.exists() and not output.with_suffix(".xyz.png").exists()


def test_plot_output_names_the_file_it_writes(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, trained_run: Path
) -> None:
    folder = tmp_path / "figures"
    folder.mkdir()
    assert main(["plot", str(trained_run), "--output", str(folder)]) == 0
    written = folder / "learning_curves.png"
    assert f"Wrote {written}\n" in capsys.readouterr().out
    assert written.read_bytes()[:4] == b"\x89PNG" and not folder.with_suffix(".png").exists()
    assert main(["plot", str(trained_run), "--output", str(tmp_path / "curve")]) == 0
    assert f"Wrote {tmp_path / 'curve.png'}\n" in capsys.readouterr().out
    assert (tmp_path / "curve.png").is_file()
    assert main(["plot", str(trained_run), "--output", str(tmp_path / "curve.svg")]) == 0
    assert (tmp_path / "curve.svg").read_text().lstrip().startswith("<?xml")


def test_plot_of_a_folder_that_is_no_run(tmp_path: Path) -> None:
    result = run_cli("plot", str(tmp_path), "--output", str(tmp_path / "c.png"))
    assert_usage_error(result, "progress.csv", str(tmp_path))


def test_export_of_a_folder_without_dataset(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    run = fake_run(tmp_path / "run")
    result = run_cli("export", str(run), "--format", "minari")
    assert_usage_error(result, "no dataset.npz", str(run))
    line = error_in_process(capsys, "export", str(run), "--format", "d4rl")
    assert "--format" in line and "minari" in line


def test_data_ocr_of_a_missing_file(tmp_path: Path) -> None:
    result = run_cli("data", "ocr", str(tmp_path / "letter.data"), "-o", str(tmp_path / "o.npz"))
    assert_usage_error(result, "No letter.data at", str(tmp_path / "letter.data"))


# --- play, the extras of the entry points -----------------------------------------------------


def test_play_without_pygame_names_the_human_extra(tmp_path: Path) -> None:
    keys = tmp_path / "keys.txt"
    keys.write_text("5: right\n")
    args = ["play", "--env", "CartPole-v1", "--keys-script", str(keys), "--rate", "0"]
    result = cli_without(("pygame",), *args, "--log-folder", str(tmp_path), cwd=tmp_path)
    assert_usage_error(
        result, "dagger-gym play", "[human] extra", 'pip install "dagger-gym[human]"'
    )
    assert not (tmp_path / "dagger").exists()


@pytest.mark.parametrize(
    ("screenshot", "fragment"),
    [
        ("no/such/dir/x.png", "there is no folder"),
        ("shot.gif", ".png"),
        (".", "is a folder"),
    ],
)
def test_play_checks_the_screenshot_path_before_the_session(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    screenshot: str,
    fragment: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    args = ["play", "--env", "CartPole-v1", "--rate", "0", "--screenshot", screenshot]
    line = error_in_process(capsys, *args, "--log-folder", str(tmp_path / "logs"))
    assert f"--screenshot {screenshot}" in line and fragment in line
    assert not (tmp_path / "logs").exists()


@pytest.mark.parametrize(
    ("script", "modules", "extra", "run"),
    [
        ("fetch_speed.py", ("gymnasium_robotics",), "mujoco", ["--steps", "1"]),
        ("highway_speed.py", ("highway_env",), "highway", ["--steps", "1"]),
        ("distributed_collection.py", ("ray",), "ray", ["--rounds", "1"]),
    ],
)
def test_benchmarks_without_their_extra_say_which_to_install(
    tmp_path: Path, script: str, modules: tuple[str, ...], extra: str, run: list[str]
) -> None:
    path = ROOT / "benchmarks" / script
    install = f'pip install "dagger-gym[{extra}]"'
    for argv, code in ((["--help"], 0), (run, 2)):
        launch = (
            f"import runpy\nsys.path.insert(0, {str(path.parent)!r})\n"
            f"sys.argv = [{str(path)!r}, *{argv!r}]\n"
            f"runpy.run_path({str(path)!r}, run_name='__main__')\n"
        )
        result = without_modules(modules, launch, cwd=tmp_path)
        assert result.returncode == code, (argv, result.stdout, result.stderr)
        assert "Traceback" not in result.stderr, result.stderr
        if code == 0:
            assert install in result.stdout, result.stdout
        else:
            (line,) = result.stderr.splitlines()
            assert line.startswith(f"{script}: error:") and install in line, line


# --- the run folder of a command that fails -----------------------------------------------


def test_a_run_folder_without_a_saved_round_is_removed_when_the_command_fails(
    tmp_path: Path,
) -> None:
    from dagger_gym.runs import removed_on_failure, write_run_files

    run_dir = tmp_path / "logs" / "dagger" / "CartPole-v1_1"
    with pytest.raises(RuntimeError, match="round 1 failed"), removed_on_failure(run_dir):
        write_run_files(run_dir, {"algo": "dagger"}, ["dagger-gym", "train"])
        raise RuntimeError("round 1 failed")
    assert not (tmp_path / "logs").exists()  # and the folders made for it
    # A folder with a saved round resumes: it stays.
    with pytest.raises(KeyboardInterrupt), removed_on_failure(run_dir):
        write_run_files(run_dir, {"algo": "dagger"}, ["dagger-gym", "train"])
        (run_dir / "dataset.npz").write_bytes(b"round 1")
        raise KeyboardInterrupt
    assert (run_dir / "dataset.npz").is_file()
    # A folder that was there before is never removed; nor are parents that hold other runs.
    other = tmp_path / "logs" / "dagger" / "CartPole-v1_2"
    with pytest.raises(RuntimeError), removed_on_failure(other):
        write_run_files(other, {"algo": "dagger"}, ["dagger-gym", "train"])
        raise RuntimeError
    assert not other.exists() and run_dir.is_dir()
    existing = tmp_path / "logs" / "dagger" / "CartPole-v1_3"
    existing.mkdir()
    with pytest.raises(RuntimeError), removed_on_failure(existing):
        raise RuntimeError
    assert existing.is_dir()
