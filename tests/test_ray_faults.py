"""Ray collection fails fast and says what to do (issue 19): faults, addresses, arguments.

Loopback only, every wait bounded. Ray's temporary folder (where ``ray start --head`` records
the current cluster) is a fresh folder of this module's (``RAY_TMPDIR``), so that neither the
user's ``/tmp/ray`` nor another test run's cluster is read or written. The tests run in three
groups, in this order: without Ray; on a Ray this process starts alone; on a simulated cluster
(``ray.cluster_utils.Cluster``: two nodes of one CPU each, the head and one more).
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import ray
import torch
from ray.cluster_utils import Cluster
from support import signal_after, simulated_cluster, wait_for_file

from dagger_gym.experts import CostlyExpert, expert_for
from dagger_gym.trainers import DAgger
from dagger_gym.trainers.collectors.ray import CollectionFailed, check_collector_kwargs
from dagger_gym.trainers.collectors.ray.cluster import (
    connect,
    current_cluster_file,
    started_here,
)

FAST = {"learner_kwargs": {"gradient_steps": 20}, "n_eval_episodes": 0, "seed": 0}
"""Short updates, no evaluation: these tests are about collection."""


@pytest.fixture(scope="module", autouse=True)
def ray_tmpdir() -> Iterator[Path]:
    """A short folder of this module's as Ray's temporary folder; no ``RAY_ADDRESS``."""
    torch.set_num_threads(1)
    if ray.is_initialized():
        ray.shutdown()
    folder = Path(tempfile.mkdtemp(prefix="dgr", dir="/tmp"))  # short: Ray's socket paths
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("RAY_TMPDIR", str(folder))
        patch.delenv("RAY_ADDRESS", raising=False)
        yield folder
        if ray.is_initialized():
            ray.shutdown()
    shutil.rmtree(folder, ignore_errors=True)


def _dead_port() -> int:
    """A loopback port where nothing listens (bound, then closed)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


# ---------------------------------------------------------------------------------- no Ray
def test_check_collector_kwargs_names_the_bad_key_its_match_and_the_valid_keys() -> None:
    with pytest.raises(ValueError, match="unknown key") as info:
        check_collector_kwargs({"max_restart": 3})
    message = str(info.value)
    assert "'max_restart'" in message and "Did you mean 'max_restarts'?" in message
    assert "max_restarts, num_cpus, start_timeout, timeout" in message and "\n" not in message
    with pytest.raises(ValueError, match=r"'address'\. Pass ray_address= to the trainer"):
        check_collector_kwargs({"address": "auto"})
    check_collector_kwargs({"max_restarts": 0, "timeout": None, "num_cpus": 0.5})
    check_collector_kwargs(None)


def test_a_typo_in_collector_kwargs_fails_when_the_trainer_is_built() -> None:
    with pytest.raises(ValueError, match=r"'max_restart'\. Did you mean 'max_restarts'\?"):
        DAgger("MlpPolicy", "CartPole-v1", collector="ray", collector_kwargs={"max_restart": 3})


def test_an_address_where_nothing_listens_is_one_clear_line() -> None:
    model = DAgger("MlpPolicy", "CartPole-v1", collector="ray", ray_address="127.0.0.1:1")
    began = time.monotonic()
    with pytest.raises(RuntimeError) as info:  # RayUnreachable (a ConnectionError too)
        model.learn(100)
    assert time.monotonic() - began < 10
    message = str(info.value)
    assert "\n" not in message and isinstance(info.value, ConnectionError)
    assert re.search(r"No Ray cluster answers at ray_address='127\.0\.0\.1:1'", message)
    assert "nothing listens there" in message
    assert "ray start --head" in message and "ray_address=None" in message
    assert not ray.is_initialized()


# ------------------------------------------------------------- a Ray this process starts
@pytest.fixture(scope="class")
def local_ray() -> Iterator[None]:
    """No Ray at first; the one the class's tests start (on this machine alone) shut down."""
    if ray.is_initialized():
        ray.shutdown()
    yield
    if ray.is_initialized():
        ray.shutdown()


@pytest.mark.usefixtures("local_ray")
class TestALocalRay:
    """One Ray started by this process alone, shared by the class's tests, then shut down."""

    def test_a_dead_head_in_the_current_cluster_file_means_a_local_ray(
        self, ray_tmpdir: Path, monkeypatch: pytest.MonkeyPatch
    ) -> None:
        # Ray dials a recorded head 20 times, 40 s each; once here, should anything dial it.
        monkeypatch.setattr(ray._private.ray_constants, "NUM_REDIS_GET_RETRIES", 1, raising=False)
        stale = current_cluster_file()
        assert stale.is_relative_to(ray_tmpdir)  # never the user's /tmp/ray
        stale.parent.mkdir(parents=True, exist_ok=True)
        dead = f"127.0.0.1:{_dead_port()}"
        stale.write_text(dead, encoding="utf-8")
        pattern = rf"{re.escape(str(stale))} names a Ray head at {dead} where nothing answers"
        began = time.monotonic()
        with pytest.warns(UserWarning, match=pattern + r".*on this machine alone"):
            assert connect(ray, None) is True
        assert time.monotonic() - began < 60
        assert ray.is_initialized() and started_here(ray)
        assert ray.get_runtime_context().gcs_address != dead
        assert ray.cluster_resources().get("CPU", 0) >= 1

    def test_a_local_ray_too_small_for_the_workers_fails_at_once(self) -> None:
        workers = (os.cpu_count() or 1) + 1  # more than Ray can count on this machine
        model = DAgger(
            "MlpPolicy",
            "CartPole-v1",
            collector="ray",
            num_workers=workers,
            collector_kwargs={"start_timeout": 60.0},
        )
        began = time.monotonic()
        with pytest.raises(CollectionFailed) as info:
            model.learn(100)  # starts the local Ray itself if the test runs alone
        assert time.monotonic() - began < 45  # at once, not after start_timeout
        message = str(info.value)
        assert f"{workers} workers of num_cpus=1 need {workers} CPUs" in message
        assert "started on this machine alone" in message
        cpus = int(ray.cluster_resources()["CPU"])
        assert f"has {cpus}" in message and f"num_workers={cpus}" in message
        assert "collector_kwargs={'num_cpus':" in message and "ray_address=" in message
        assert model.collector.workers == []


# -------------------------------------------------------------- a cluster of two CPUs
@pytest.fixture(scope="module")
def two_nodes(ray_tmpdir: Path) -> Iterator[Cluster]:
    with simulated_cluster(head_cpus=1, node_cpus=[1]) as cluster:
        yield cluster


def _dagger(tmp_path: Path, expert: Any, steps: int, **kwargs: Any) -> DAgger:
    """DAgger on CartPole collected by 2 workers x 2 envs (``kwargs``: collector_kwargs)."""
    return DAgger(
        "MlpPolicy",
        "CartPole-v1",
        expert=expert,
        n_envs=4,
        steps_per_round=steps,
        collector="ray",
        num_workers=2,
        collector_kwargs=kwargs,
        checkpoint_dir=tmp_path / "run",
        **FAST,
    )


def _learn_with_fault(model: DAgger, total: int, marker: Path, fault: Any, done: list[Any]) -> None:
    """``model.learn(total)`` while a thread applies ``fault(marker's text)`` once it appears.

    The thread waits exactly as long as ``learn`` runs and appends what ``fault`` returned to
    ``done``.
    """
    running = threading.Event()
    running.set()

    def watch() -> None:
        written = wait_for_file(marker, running=running)
        if written is not None:
            done.append(fault(written))

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    try:
        model.learn(total)
    finally:
        running.clear()
        thread.join(timeout=30)


def test_shards_slower_than_the_timeout_say_so(two_nodes: Cluster, tmp_path: Path) -> None:
    slow = CostlyExpert(expert_for("CartPole-v1"), 0.01)  # a worker's 200 labels: 2 s
    model = _dagger(tmp_path, slow, 400, timeout=0.5, max_restarts=1, start_timeout=60.0)
    with pytest.raises(CollectionFailed) as info:
        model.learn(400)
    message = str(info.value)
    assert "Round 1 could not be collected: shards timed out 2 times" in message
    assert "collector_kwargs['timeout']=0.5 s" in message and "died" not in message
    assert "raise collector_kwargs['timeout']" in message
    assert model.collector.workers == []  # stopped with the round
    assert model.collector.replacements.sum() == 1  # the second timeout is past max_restarts


def test_a_failed_round_releases_its_workers_so_a_resume_can_start(
    two_nodes: Cluster, tmp_path: Path
) -> None:
    marker = tmp_path / "marker"
    # 2 ms a label: a worker's 200 labels of a round take 0.4 s; the kill comes in round 2.
    slow = CostlyExpert(expert_for("CartPole-v1"), 0.002)
    expert = signal_after(slow, labels=300, path=marker)
    limits = {"timeout": 60.0, "start_timeout": 45.0}
    model = _dagger(tmp_path, expert, 400, max_restarts=0, **limits)

    def kill(written: str) -> int:
        pid = int(written.split()[0])
        os.kill(pid, signal.SIGKILL)  # a Ray worker of this test's cluster, by its PID
        return pid

    killed: list[Any] = []
    with pytest.raises(CollectionFailed, match=r"Round 2 could not be collected: workers died"):
        _learn_with_fault(model, 1_200, marker, kill, killed)
    assert killed, "no worker was killed"  # (the round failed otherwise)
    assert model.collector.workers == []  # the survivor's CPU is free again
    assert len(model.dataset) == 400  # round 1 only
    resumed = DAgger.resume(tmp_path / "run", env="CartPole-v1", collector_kwargs=limits)
    assert resumed.collector_type == "ray" and len(resumed.dataset) == 400
    resumed.learn(400, reset_num_timesteps=False)  # 2 workers on the cluster's 2 CPUs
    assert len(resumed.dataset) == 800
    resumed.collector.close()


def test_a_node_lost_without_cpus_to_spare_fails_within_start_timeout(
    two_nodes: Cluster, tmp_path: Path
) -> None:
    """Last of the module: it leaves the cluster one node short.

    The workers start under a generous ``start_timeout`` (a loaded machine takes seconds to
    import torch in a new worker); the fault lowers it to 3 s before it removes the node that
    is not the head (one worker is on each), so that the lost worker's replacement gets 3 s.
    """
    marker = tmp_path / "marker"
    slow = CostlyExpert(expert_for("CartPole-v1"), 0.002)
    expert = signal_after(slow, labels=100, path=marker)  # a worker labels 200 a round
    model = _dagger(tmp_path, expert, 400, timeout=10.0, max_restarts=1, start_timeout=60.0)

    def remove(written: str) -> float:
        (node,) = two_nodes.worker_nodes
        model.collector.start_timeout = 3.0
        two_nodes.remove_node(node)
        return time.monotonic()

    removed: list[Any] = []
    with pytest.raises(CollectionFailed) as info:
        _learn_with_fault(model, 400, marker, remove, removed)
    assert removed, f"no node was removed: {info.value}"
    assert time.monotonic() - removed[0] < 3.0 + 20.0  # start_timeout, and detecting the loss
    message = str(info.value)
    assert re.search(
        r"Round 1 could not be collected: worker \d was lost and its replacement did not start "
        r"within start_timeout=3 s: 2 workers of num_cpus=1 need 2 CPUs and the Ray cluster "
        r"has 1 ",
        message,
    ), message
    assert "Add nodes" in message and "fewer num_workers" in message
    assert model.collector.workers == []
    assert len(model.dataset) == 0  # nothing of the round
