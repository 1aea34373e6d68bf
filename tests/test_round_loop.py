"""The one round loop: runs killed at random moments resume with every row once; files explain.

Every trainer shares :class:`~dagger_gym.trainers.loop.rounds.RoundAlgorithm` (budget, rounds,
best round, evaluation seeds, logs, checkpoints, ``resume``). These tests hold it where the
copies it replaced lost data: a checkpointed system-identification run SIGKILLed mid-round and
resumed, a finite-MDP run likewise, a neural model saved and loaded, and files of one family
given to another.
"""

from __future__ import annotations

import ast
import json
import multiprocessing
import os
import signal
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from dagger_gym.data import AggregatedDataset
from dagger_gym.trainers import DAgger, DAggerSysID, OptimisticSysID
from dagger_gym.trainers.algorithms.bc import BC
from dagger_gym.trainers.files.errors import ModelFileError
from dagger_gym.trainers.sysid.algorithms import BatchSysID

torch.set_num_threads(1)
ROOT = Path(__file__).resolve().parents[1]
HOVER = "DaggerGym/HelicopterHover-v0"
KILLS = 20


def _sysid(folder: Path | None = None) -> DAggerSysID:
    return DAggerSysID(
        "LinearModel",
        HOVER,
        exploration="e",
        transitions_per_round=40,
        n_eval_episodes=1,
        seed=3,
        checkpoint_dir=folder,
    )


def _optimistic(folder: Path | None = None) -> OptimisticSysID:
    return OptimisticSysID("DaggerGym/RiverSwim-v0", replan=60, seed=3, checkpoint_dir=folder)


def _continue(make, resume, folder: Path, total: int) -> None:
    """One life of a run: resume it if a round was checkpointed, then learn to ``total``."""
    if (folder / "model.zip").exists():
        model = resume(folder)
    else:
        model = make(folder)
    if model.num_timesteps < total:
        model.learn(total - model.num_timesteps)


def _kill_and_resume(make, resume, folder: Path, total: int, seed: int) -> None:
    """Run the training in a forked child, SIGKILL it at a random moment, ``KILLS`` times."""
    context = multiprocessing.get_context("fork")  # the child needs no imports: fast, any load
    rng = np.random.default_rng(seed)
    killed = 0
    while killed < KILLS:
        child = context.Process(target=_continue, args=(make, resume, folder, total))
        child.start()
        child.join(timeout=float(rng.uniform(0.0, 0.25)))
        if child.is_alive():
            os.kill(child.pid, signal.SIGKILL)  # our own child, by its PID
            killed += 1
        child.join()
        if child.exitcode == 0 and killed < KILLS:  # it finished before the kill: go again
            for name in ("model.zip", "dataset.npz"):
                (folder / name).unlink()
    _continue(make, resume, folder, total)


def test_a_sysid_run_killed_twenty_times_keeps_every_transition_once(tmp_path):
    total = 1_200  # 30 rounds
    _kill_and_resume(_sysid, lambda folder: DAggerSysID.resume(folder, HOVER), tmp_path, total, 0)
    resumed = DAggerSysID.resume(tmp_path, HOVER)
    whole = _sysid().learn(total)
    assert resumed.num_timesteps == len(resumed.dataset) == total
    np.testing.assert_array_equal(np.bincount(resumed.dataset.rounds)[1:], np.full(30, 40))
    # Each round's transitions depend only on (seed, round) and the model: the run killed 20
    # times holds exactly the uninterrupted run's data, round for round.
    for column in ("states", "controls", "next_states", "steps", "rounds", "sources"):
        np.testing.assert_array_equal(
            getattr(resumed.dataset, column), getattr(whole.dataset, column)
        )
    assert [row["round"] for row in resumed.round_history] == list(range(1, 31))
    assert resumed.best_round == whole.best_round
    assert resumed.best_cost == pytest.approx(whole.best_cost)


def test_an_optimistic_run_killed_twenty_times_keeps_every_step_once(tmp_path):
    total = 3_000  # 50 rounds of 60 steps

    def resume(folder):
        return OptimisticSysID.resume(folder, "DaggerGym/RiverSwim-v0")

    _kill_and_resume(_optimistic, resume, tmp_path, total, 1)
    model = resume(tmp_path)
    data = model.dataset
    assert model.num_timesteps == len(data) == total
    np.testing.assert_array_equal(data.steps, np.arange(total))  # no step lost, none twice
    np.testing.assert_array_equal(np.bincount(data.rounds)[1:], np.full(50, 60))
    states, actions, next_states = (
        c[:, 0].astype(int) for c in (data.states, data.controls, data.next_states)
    )
    counts = np.zeros_like(model.counts)
    np.add.at(counts, (states, actions, next_states), 1)
    np.testing.assert_array_equal(model.counts, counts)  # the model is exactly its data
    assert model.round_history[-1]["regret"] == pytest.approx(
        np.sum(model.step_costs) - total * model.optimal_average_cost
    )


def test_optimistic_sysid_saves_loads_and_goes_on(tmp_path):
    model = _optimistic().learn(600)
    model.save(tmp_path / "model.zip")
    loaded = OptimisticSysID.load(tmp_path / "model.zip", "DaggerGym/RiverSwim-v0")
    np.testing.assert_array_equal(loaded.counts, model.counts)
    states = np.arange(model.n_states)
    np.testing.assert_array_equal(loaded.predict(states)[0], model.predict(states)[0])
    assert loaded.round_history == model.round_history
    loaded.learn(120)
    assert loaded.num_timesteps == 720 and loaded.counts.sum() == 720


def test_a_neural_model_keeps_its_data_across_save_and_load(tmp_path):
    def trainer():
        return DAggerSysID(
            "NeuralModel",
            HOVER,
            exploration="e",
            transitions_per_round=300,
            n_eval_episodes=1,
            seed=0,
            model_kwargs={"learner_kwargs": {"gradient_steps": 5}},
        )

    model = trainer().learn(900)
    model.save(tmp_path / "model.zip")
    loaded = DAggerSysID.load(tmp_path / "model.zip", HOVER)
    assert len(loaded.model.dataset) == len(model.model.dataset) == 900
    np.testing.assert_array_equal(loaded.model.dataset.rounds, model.model.dataset.rounds)
    x = np.zeros((2, model.model.state_dim))
    u = np.zeros((2, model.model.control_dim))
    np.testing.assert_allclose(loaded.model.predict(x, u), model.model.predict(x, u), rtol=1e-6)
    loaded.learn(300)
    assert len(loaded.model.dataset) == 1_200  # as the uninterrupted run would hold


# ---------------------------------------------------------------------- files of another kind
@pytest.fixture(scope="module")
def sysid_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sysid")
    model = DAggerSysID("LinearModel", HOVER, exploration="e", transitions_per_round=100, seed=0)
    model.learn(100)
    model.save(folder / "model.zip")
    model.save_dataset(folder / "transitions.npz")
    return folder


def test_an_imitation_trainer_names_the_class_of_a_sysid_file(sysid_file):
    with pytest.raises(ModelFileError, match=r"DAggerSysID.*DAggerSysID\.load"):
        DAgger.load(sysid_file / "model.zip")


def _damaged_files(folder: Path, original: Path) -> dict[str, Path]:
    raw = original.read_bytes()
    cases = {
        "empty": b"",
        "truncated": raw[: len(raw) // 2],
        "text": b"hello, not a model\n",
        "garbage zip": b"PK\x03\x04" + os.urandom(200),
    }
    paths = {}
    for name, content in cases.items():
        path = folder / f"{name.replace(' ', '_')}.zip"
        path.write_bytes(content)
        paths[name] = path
    with np.load(original, allow_pickle=False) as data:
        arrays = {key: np.array(data[key]) for key in data.files}
    config = json.loads(str(arrays["config"]))
    config["round"] = "three"
    archives = {
        "broken settings": dict(arrays, config=np.array("{not json")),
        "no model": {k: v for k, v in arrays.items() if not k.startswith("model.")},
        "bad value": dict(arrays, config=np.array(json.dumps(config))),
    }
    for name, content in archives.items():
        paths[name] = _write_npz(folder / f"{name.replace(' ', '_')}.zip", content)
    return paths


def _write_npz(path: Path, arrays: dict) -> Path:
    with open(path, "wb") as handle:  # exactly this name (np.savez would append .npz)
        np.savez(handle, **arrays)
    return path


def test_damaged_sysid_files_get_one_clear_error_each(sysid_file, tmp_path):
    for case, path in _damaged_files(tmp_path, sysid_file / "model.zip").items():
        with pytest.raises(ModelFileError) as caught:
            DAggerSysID.load(path, HOVER)
        message = str(caught.value)
        assert str(path) in message, case
        assert "\n" not in message, case
        assert "does not exist" not in message, case


def test_files_of_other_kinds_are_named_when_a_sysid_trainer_loads_them(sysid_file, tmp_path):
    bc = BC("MlpPolicy", "CartPole-v1", steps_per_round=50, n_eval_episodes=0, seed=0)
    bc.learn(50)
    bc.save(tmp_path / "bc.zip")
    bc.save_dataset(tmp_path / "labels.npz")
    expected = {
        tmp_path / "bc.zip": "imitation model",
        tmp_path / "labels.npz": "dataset of an imitation trainer",
        sysid_file / "transitions.npz": "dataset of transitions",
        sysid_file / "model.zip": r"holds a DAggerSysID, not a BatchSysID.*DAggerSysID\.load",
    }
    for path, what in expected.items():
        with pytest.raises(ModelFileError, match=what):
            BatchSysID.load(path, HOVER)
    assert isinstance(AggregatedDataset.load(tmp_path / "labels.npz"), AggregatedDataset)


def test_a_sysid_file_of_the_previous_release_still_loads(sysid_file, tmp_path):
    with np.load(sysid_file / "model.zip", allow_pickle=False) as data:
        arrays = {key: np.array(data[key]) for key in data.files}
    config = json.loads(str(arrays["config"]))
    for key in ("collection_seed", "best_score"):  # 0.1.0 had neither
        config.pop(key)
    old = {k: v for k, v in arrays.items() if not k.startswith("best_policy.")}
    old.update(format=np.array("dagger-gym-sysid-1"), config=np.array(json.dumps(config)))
    _write_npz(tmp_path / "old.zip", old)
    loaded = DAggerSysID.load(tmp_path / "old.zip", HOVER)
    assert loaded.num_timesteps == 100 and loaded.policy is not None
    assert zipfile.is_zipfile(tmp_path / "old.zip")


# ---------------------------------------------------------------------- layers
LOWER = ("envs", "data", "learners", "policies", "control", "ioc", "sysid", "structured", "experts")


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
    return names


def _package_of(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "dagger_gym" or len(parts) < 2:
        return None
    return ".".join(parts[:3]) if parts[1] == "trainers" and len(parts) > 2 else ".".join(parts[:2])


def _library_files() -> dict[Path, str]:
    files = {}
    for folder, package in (
        ("dagger_gym", "dagger_gym"),
        ("trainers", "dagger_gym.trainers"),
        ("wrappers", "dagger_gym.wrappers"),
        ("zoo", "dagger_gym.zoo"),
    ):
        for path in (ROOT / folder).rglob("*.py"):
            relative = path.relative_to(ROOT / folder).with_suffix("")
            module = ".".join((package, *relative.parts)).removesuffix(".__init__")
            files[path] = module
    return files


def test_no_lower_layer_imports_the_trainers():
    for path, module in _library_files().items():
        if _package_of(module) in {f"dagger_gym.{name}" for name in LOWER}:
            upward = sorted(
                name for name in _imports(path) if name.startswith("dagger_gym.trainers")
            )
            assert not upward, f"{path.relative_to(ROOT)} imports {upward}"


def test_no_import_cycle_between_packages():
    edges: dict[str, set[str]] = {}
    for path, module in _library_files().items():
        source = _package_of(module)
        for name in _imports(path):
            target = _package_of(name)
            if source and target and target != source and not source.startswith(target + "."):
                if target == "dagger_gym.trainers" and source.startswith("dagger_gym.trainers."):
                    continue  # a sub-package's own parent (its __init__ re-exports)
                edges.setdefault(source, set()).add(target)

    def cycle_from(start: str, node: str, seen: tuple[str, ...]) -> tuple[str, ...] | None:
        for nxt in sorted(edges.get(node, ())):
            if nxt == start:
                return (*seen, nxt)
            if nxt not in seen:
                found = cycle_from(start, nxt, (*seen, nxt))
                if found:
                    return found
        return None

    for package in sorted(edges):
        cycle = cycle_from(package, package, (package,))
        assert cycle is None, " -> ".join(cycle)


def test_an_imitation_model_of_the_previous_release_still_loads(tmp_path):
    model = DAgger("MlpPolicy", "CartPole-v1", steps_per_round=50, n_eval_episodes=0, seed=0)
    model.learn(50)
    model.save(tmp_path / "new.zip")
    with (
        zipfile.ZipFile(tmp_path / "new.zip") as new,
        zipfile.ZipFile(tmp_path / "old.zip", "w") as old,
    ):
        for entry in new.namelist():
            content = new.read(entry)
            if entry == "dagger_gym.json":  # 0.1.0 kept DAgger in dagger_gym.trainers.dagger
                description = json.loads(content)
                description["trainer"]["module"] = "dagger_gym.trainers.dagger"
                content = json.dumps(description).encode()
            old.writestr(entry, content)
    loaded = DAgger.load(tmp_path / "old.zip")
    obs = np.zeros((3, 4), dtype=np.float32)
    np.testing.assert_array_equal(loaded.predict(obs)[0], model.predict(obs)[0])
    with pytest.raises(ModelFileError, match=r"holds a DAgger model.*DAgger\.load"):
        BC.load(tmp_path / "old.zip")
