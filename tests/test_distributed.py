"""Collection on Ray (dagger_gym.trainers.collectors.ray): same datasets as local, faults survived.

Every test runs on one simulated multi-node cluster (``ray.cluster_utils.Cluster``: a head
with no CPUs, so that workers land on the worker nodes, and three nodes of one CPU each),
loopback only, every wait bounded by a timeout.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import ray
import torch
from ray.cluster_utils import Cluster
from support import signal_after, simulated_cluster, wait_for_file

from dagger_gym.experts import CostlyExpert, expert_for
from dagger_gym.trainers import SEARN, AggreVaTe, DAgger, DAggerSysID, ForwardTraining
from dagger_gym.trainers.collectors.ray import CollectionFailed, RayCollector

TIMEOUT = {"timeout": 120.0}
"""No shard may take longer: a hung test fails instead of waiting forever."""
FAST = {"learner_kwargs": {"gradient_steps": 100}}
"""Short updates: these tests are about collection."""


@pytest.fixture(scope="module")
def cluster() -> Iterator[Cluster]:
    torch.set_num_threads(1)
    with simulated_cluster(head_cpus=0, node_cpus=[1, 1, 1]) as cluster:
        yield cluster


def _pair(
    trainer: type, env_id: str = "CartPole-v1", steps: int = 301, rounds: int = 3, **kwargs: Any
) -> tuple[Any, Any]:
    """A local run with 4 envs and a Ray run with 2 workers x 2 envs, same seed."""
    kwargs = {
        "steps_per_round": steps,
        "n_eval_episodes": 3,
        "seed": 3,
        "n_envs": 4,
        **FAST,
        **kwargs,
    }
    local = trainer("MlpPolicy", env_id, **kwargs).learn(steps * rounds)
    ray_kwargs = {"collector": "ray", "num_workers": 2, "collector_kwargs": TIMEOUT}
    remote = trainer("MlpPolicy", env_id, **ray_kwargs, **kwargs).learn(steps * rounds)
    remote.collector.close()
    return local, remote


def _assert_same_dataset(a: Any, b: Any) -> None:
    assert len(a) == len(b) > 0
    for name in ("observations", "actions", "episodes", "steps", "rounds", "weights"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    if a.costs is not None:
        np.testing.assert_array_equal(a.costs, b.costs)


@pytest.mark.parametrize(
    ("trainer", "kwargs"),
    [
        (DAgger, {"beta_schedule": 0.5}),  # learner and expert both act in every round
        (SEARN, {"alpha": 0.5}),  # costs from rollouts of cloned states, in the workers
        (AggreVaTe, {"sample_probability": 0.2, "rollout_horizon": 10}),
    ],
)
def test_a_ray_run_equals_a_local_run(cluster: Cluster, trainer: type, kwargs: dict) -> None:
    local, remote = _pair(trainer, **kwargs)
    _assert_same_dataset(local.dataset, remote.dataset)
    for key in ("expert_action_fraction", "eval_mean_reward", "eval_mean_ep_length"):
        if trainer is SEARN and key.startswith("eval"):
            continue  # a mixture's evaluation draws depend on how episodes are batched
        assert [r[key] for r in local.round_history] == [r[key] for r in remote.round_history]
    if trainer is not DAgger:  # the rollouts ran in the workers, step for step
        assert remote.collector.simulated_steps == local._cost_to_go.simulated_steps > 0
    # Same data, same learner seed: the same policy after every round.
    for x, y in zip(local.policy.parameters(), remote.policy.parameters(), strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=0)


def test_privileged_expert_labels_inside_the_workers(cluster: Cluster) -> None:
    """The platformer's planner (it reads the simulator) runs next to its env in the worker."""
    local, remote = _pair(
        DAgger, "DaggerGym/Platformer-v0", steps=60, rounds=2, n_envs=2, n_eval_episodes=0
    )
    _assert_same_dataset(local.dataset, remote.dataset)


def _expected_share(steps_per_round: int, n_envs: int) -> np.ndarray:
    """Rows each env adds to a round: the round's last vectorised step keeps the first envs."""
    return np.array([len(range(j, steps_per_round, n_envs)) for j in range(n_envs)])


def _assert_counted_exactly(model: Any, rounds: int, steps_per_round: int) -> None:
    dataset = model.dataset
    assert len(dataset) == rounds * steps_per_round
    n_envs = model.collector.n_envs
    for round_number in range(1, rounds + 1):
        in_round = dataset.rounds == round_number
        assert in_round.sum() == steps_per_round
    # No label twice: an (episode, step) pair is one visit of one env.
    pairs = set(zip(dataset.episodes.tolist(), dataset.steps.tolist(), strict=True))
    assert len(pairs) == len(dataset)
    # Each env added its share, in the killed round too.
    envs = (dataset.episodes - model.collector.first_episode) % n_envs
    for round_number in range(1, rounds + 1):
        counts = np.bincount(envs[dataset.rounds == round_number], minlength=n_envs)
        np.testing.assert_array_equal(counts, _expected_share(steps_per_round, n_envs))


def _slow_dagger(tmp_path: Path, expert: Any, **kwargs: Any) -> DAgger:
    return DAgger(
        "MlpPolicy",
        "CartPole-v1",
        expert=expert,
        n_envs=4,
        steps_per_round=400,
        n_eval_episodes=0,
        seed=0,
        collector="ray",
        num_workers=2,
        collector_kwargs={**TIMEOUT, **kwargs},
        checkpoint_dir=tmp_path / "run",
        **FAST,
    )


def _in_background(action: Any) -> threading.Thread:
    thread = threading.Thread(target=action, daemon=True)
    thread.start()
    return thread


def _kill_the_writer(marker: Path, running: threading.Event, killed: list[int]) -> None:
    """SIGKILL the process that writes ``marker`` (its PID first), if it does while running."""
    written = wait_for_file(marker, running=running)
    if written is not None:
        pid = int(written.split()[0])
        os.kill(pid, signal.SIGKILL)  # a Ray worker of this test's cluster, by its PID
        killed.append(pid)


def _learn_while(model: DAgger, total: int, running: threading.Event) -> None:
    """``model.learn(total)`` with ``running`` set for as long as it lasts (the faults' clock)."""
    try:
        model.learn(total)
    finally:
        running.clear()


def test_a_worker_killed_by_its_pid_mid_round_is_replaced(cluster: Cluster, tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    # 2 ms per label: a worker's 200 labels of a round take 0.4 s; the kill comes in round 2.
    slow = CostlyExpert(expert_for("CartPole-v1"), 0.002)
    model = _slow_dagger(tmp_path, signal_after(slow, labels=300, path=marker))
    killed: list[int] = []
    running = threading.Event()
    running.set()

    thread = _in_background(lambda: _kill_the_writer(marker, running, killed))
    _learn_while(model, 1_200, running)
    thread.join()
    assert killed, "the worker was never killed"
    collector: RayCollector = model.collector
    assert collector.replacements.sum() == 1
    pids = ray.get([worker.pid.remote() for worker in collector.workers], timeout=60)
    assert killed[0] not in pids
    _assert_counted_exactly(model, rounds=3, steps_per_round=400)
    collector.close()


def test_a_node_removed_mid_round_is_survived(cluster: Cluster, tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    slow = CostlyExpert(expert_for("CartPole-v1"), 0.002)
    model = _slow_dagger(tmp_path, signal_after(slow, labels=300, path=marker))
    removed: list[str] = []
    running = threading.Event()
    running.set()

    def remove() -> None:
        written = wait_for_file(marker, running=running)
        if written is None:
            return
        node_id = written.split()[1]
        node = next(n for n in cluster.list_all_nodes() if n.node_id == node_id)
        assert node is not cluster.head_node
        cluster.remove_node(node)
        removed.append(node_id)

    thread = _in_background(remove)
    _learn_while(model, 1_200, running)
    thread.join()
    assert removed, "no node was removed"
    assert model.collector.replacements.sum() >= 1
    _assert_counted_exactly(model, rounds=3, steps_per_round=400)
    model.collector.close()
    cluster.add_node(num_cpus=1)  # the next tests find three worker nodes again
    cluster.wait_for_nodes()


def test_a_round_that_keeps_failing_stops_with_the_last_checkpoint_intact(
    cluster: Cluster, tmp_path: Path
) -> None:
    marker = tmp_path / "marker"
    slow = CostlyExpert(expert_for("CartPole-v1"), 0.002)
    model = _slow_dagger(tmp_path, signal_after(slow, labels=300, path=marker), max_restarts=0)
    running = threading.Event()
    running.set()
    killed: list[int] = []

    thread = _in_background(lambda: _kill_the_writer(marker, running, killed))
    with pytest.raises(CollectionFailed, match=r"Round 2 could not be collected.*resume"):
        _learn_while(model, 1_200, running)
    thread.join()
    assert killed, "the worker was never killed"
    assert len(model.dataset) == 400  # round 1 only: nothing of round 2 was added
    model.collector.close()
    resumed = DAgger.resume(
        tmp_path / "run", env="CartPole-v1", collector="local", n_eval_episodes=0
    )
    assert len(resumed.dataset) == 400 and resumed._round == 1
    resumed.learn(400, reset_num_timesteps=False)
    assert len(resumed.dataset) == 800


def test_a_worker_that_raises_reports_its_traceback(cluster: Cluster, tmp_path: Path) -> None:
    failing = signal_after(expert_for("CartPole-v1"), labels=50, path=tmp_path / "m", fail=True)
    model = _slow_dagger(tmp_path, failing)
    with pytest.raises(CollectionFailed, match=r"(?s)raised.*the expert failed at label 50"):
        model.learn(800)
    assert model.collector.replacements.sum() == 0  # a bug is not retried
    assert len(model.dataset) == 0
    model.collector.close()


def test_the_cli_attaches_to_a_running_cluster(cluster: Cluster, tmp_path: Path) -> None:
    """``dagger-gym train ... --collector ray --ray-address auto`` in a new process."""
    argv = ["train", "--algo", "dagger", "--env", "CartPole-v1", "--n-timesteps", "500"]
    argv += ["--collector", "ray", "--num-workers", "2", "--ray-address", "auto"]
    argv += ["--hyperparams", "n_eval_episodes=2", "--log-folder", str(tmp_path)]
    done = subprocess.run(
        [sys.executable, "-m", "dagger_gym.cli", *argv],
        capture_output=True,
        text=True,
        timeout=240,
        env={**os.environ, "RAY_ADDRESS": cluster.address},
    )
    assert done.returncode == 0, done.stderr[-3000:]
    (run,) = (tmp_path / "dagger").iterdir()
    config = (run / "config.yml").read_text(encoding="utf-8")
    assert "collector: ray" in config and "num_workers: 2" in config
    model = DAgger.load(run / "model.zip", collector="local")
    assert model.collector_type == "local" and model.num_timesteps == 500


def test_trainers_whose_rounds_end_as_they_go_refuse_ray() -> None:
    with pytest.raises(ValueError, match="cannot collect with collector=.ray.*local"):
        ForwardTraining("MlpPolicy", "CartPole-v1", collector="ray")
    with pytest.raises(ValueError, match="round_ends"):
        DAgger("MlpPolicy", "CartPole-v1", collector="ray", round_ends="episode")


def test_envs_a_worker_cannot_rebuild_are_refused(cluster: Cluster, cartpole_expert: Any) -> None:
    from gymnasium.envs.classic_control import CartPoleEnv
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    no_spec = DummyVecEnv([CartPoleEnv])
    model = DAgger("MlpPolicy", no_spec, expert=cartpole_expert, collector="ray")
    with pytest.raises(ValueError, match=r'collector="ray": copies .* from its spec'):
        model.learn(100)
    normalized = VecNormalize(DummyVecEnv([lambda: gym.make("CartPole-v1")]))
    model = DAgger("MlpPolicy", normalized, expert=cartpole_expert, collector="ray")
    with pytest.raises(ValueError, match="cannot copy the VecNormalize"):
        model.learn(100)


def test_more_workers_than_the_cluster_has_cpus_fail_with_the_fix(cluster: Cluster) -> None:
    model = DAgger(
        "MlpPolicy",
        "CartPole-v1",
        collector="ray",
        num_workers=5,  # 3 nodes of 1 CPU
        collector_kwargs={"start_timeout": 3.0},
    )
    with (
        pytest.warns(UserWarning, match="need 5 CPUs"),
        pytest.raises(CollectionFailed, match=r"did not start within 3 s.*lower num_workers"),
    ):
        model.learn(100)
    assert model.collector.workers == []  # the ones that started were stopped


def test_bad_collector_arguments_name_the_fix() -> None:
    with pytest.raises(ValueError, match="Did you mean 'ray'"):
        DAgger("MlpPolicy", "CartPole-v1", collector="rya")
    with pytest.raises(ValueError, match="num_workers=2.*envs_per_worker"):
        DAgger("MlpPolicy", "CartPole-v1", collector="ray", n_envs=3, num_workers=2)
    with pytest.raises(ValueError, match="num_workers must be a positive integer"):
        DAgger("MlpPolicy", "CartPole-v1", collector="ray", num_workers=0)
    with pytest.raises(ValueError, match='leave collector="local"'):
        DAggerSysID("linear", "DaggerGym/HelicopterHover-v0", collector="ray")
