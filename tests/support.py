"""Small envs and wrappers the tests share (on sys.path through pytest's pythonpath)."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np


def real_ocr_data() -> Path:
    """The real OCR file: the one ``DAGGER_GYM_OCR_DATA`` names, else ``../shared/data``'s."""
    from dagger_gym.envs.handwriting.corpus.ocr import resolve_ocr_path

    try:
        return resolve_ocr_path(None)  # the variable's file (or folder), as the library reads it
    except FileNotFoundError:
        return Path(__file__).resolve().parents[1].parent / "shared/data/ocr_letters.npz"


def task_ids() -> list[str]:
    """Every registered dagger-gym task id, sorted: what the registry-wide tests run on.

    A new family's ids come from its ``registration`` module (``dagger_gym.envs.FAMILIES``), so
    no test lists them.
    """
    import dagger_gym  # noqa: F401  (registers the ids)

    return sorted(env_id for env_id in gym.registry if env_id.startswith("DaggerGym/"))


def smoke_test_kwargs(env_id: str) -> dict[str, Any]:
    """The arguments the env class of ``env_id`` declares for short episodes without data.

    Raises:
        AssertionError: Naming the class attribute a new task must declare.
    """
    from gymnasium.envs.registration import load_env_creator

    import dagger_gym  # noqa: F401  (registers the ids)

    env_class = load_env_creator(gym.spec(env_id).entry_point)
    kwargs = getattr(env_class, "smoke_test_kwargs", None)
    assert isinstance(kwargs, dict), (
        f"{env_id}: {env_class.__qualname__} declares no `smoke_test_kwargs` class attribute "
        "(a dict of constructor arguments that give short episodes and need no external data, "
        "{} if the defaults do; see docs/adding-a-task.md)."
    )
    return dict(kwargs)


def make_task(env_id: str, **kwargs: Any) -> gym.Env:
    """``gymnasium.make(env_id)`` with the env's smoke-test arguments (``kwargs`` over them)."""
    return gym.make(env_id, **{**smoke_test_kwargs(env_id), **kwargs})


class RecordActions(gym.Wrapper):
    """Records every action the env executes (to compare with labels and the learner)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.executed: list[Any] = []

    def step(self, action: Any):
        self.executed.append(np.array(action, copy=True))
        return self.env.step(action)


class DictCartPole(gym.ObservationWrapper):
    """CartPole with a Dict observation: {"cart": (x, x_dot), "pole": (theta, theta_dot)}."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        box = env.observation_space
        self.observation_space = gym.spaces.Dict(
            {
                "cart": gym.spaces.Box(box.low[:2], box.high[:2], dtype=np.float32),
                "pole": gym.spaces.Box(box.low[2:], box.high[2:], dtype=np.float32),
            }
        )

    def observation(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        return {"cart": observation[:2], "pole": observation[2:]}


class DotImageEnv(gym.Env):
    """A 36x36 grey image with a bright square left or right of centre: act toward it.

    The expert is privileged (``expert_action`` reads the hidden side), the observation is a
    uint8 image, so the trainer must keep uint8 in the dataset and use CnnPolicy.
    """

    metadata = {"render_modes": []}

    def __init__(self, episode_length: int = 10) -> None:
        self.observation_space = gym.spaces.Box(0, 255, (36, 36, 1), dtype=np.uint8)
        self.action_space = gym.spaces.Discrete(2)
        self.episode_length = episode_length
        self._side = 0
        self._t = 0

    def _observation(self) -> np.ndarray:
        image = np.zeros((36, 36, 1), dtype=np.uint8)
        row = int(self.np_random.integers(4, 28))
        col = int(self.np_random.integers(2, 12)) + (20 if self._side else 0)
        image[row : row + 6, col : col + 6] = 255
        return image

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._t = 0
        self._side = int(self.np_random.integers(2))
        return self._observation(), {}

    def step(self, action: Any):
        reward = float(int(action) == self._side)
        self._t += 1
        self._side = int(self.np_random.integers(2))
        return self._observation(), reward, False, self._t >= self.episode_length, {}

    def expert_action(self) -> int:
        return self._side


def assert_same(first, second):
    """Two replayed trajectories of (observation, rest...) tuples are identical (Dict too)."""
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        if isinstance(a[0], dict):
            assert a[0].keys() == b[0].keys()
            for key in a[0]:
                np.testing.assert_array_equal(a[0][key], b[0][key])
        else:
            np.testing.assert_array_equal(a[0], b[0])
        assert a[1:] == b[1:]


def rollout(env, actions, seed=None, expert_calls=False):
    """Reset (with ``seed``) and take ``actions`` until the episode ends; what each step gave."""
    out = [(env.reset(seed=seed)[0], 0.0, False, False)]
    for action in actions:
        if expert_calls:
            env.unwrapped.expert_action()
        obs, reward, terminated, truncated, _ = env.step(action)
        out.append((obs, reward, terminated, truncated))
        if terminated or truncated:
            break
    return out


def drive(env, policy, seed):
    """One episode driven by ``policy(env)``; its final info."""
    env.reset(seed=seed)
    while True:
        _, _, terminated, truncated, info = env.step(policy(env))
        if terminated or truncated:
            return info


def run_cli(*args: str, timeout: int = 300) -> subprocess.CompletedProcess[str]:
    """Run the installed ``dagger-gym`` console script outside the source tree, as a user does."""
    command = Path(sys.executable).with_name("dagger-gym")
    return subprocess.run(
        [str(command), *args], capture_output=True, text=True, timeout=timeout, cwd=Path.home()
    )


def signal_after(expert: Any, labels: int, path: Path, fail: bool = False) -> Any:
    """``expert``, which at its ``labels``-th label in a process writes ``pid node`` to ``path``.

    Only the first process to get there writes (exclusive create): the fault tests wait for the
    file and then kill that process, or remove its node, mid-round. With ``fail=True`` it raises
    there instead (a worker whose expert raises). A local class: cloudpickle sends it to Ray
    workers by value.
    """
    from dagger_gym.experts import Expert

    class _Signal(Expert):
        privileged = expert.privileged

        def __init__(self) -> None:
            super().__init__(expert.action_space)
            self.count = 0

        def _tick(self) -> None:
            self.count += 1
            if self.count != labels:
                return
            if fail:
                raise RuntimeError(f"the expert failed at label {labels}")

            import ray

            node = ray.get_runtime_context().get_node_id()
            try:
                with open(path, "x", encoding="utf-8") as handle:
                    handle.write(f"{os.getpid()} {node}")
            except FileExistsError:
                pass

        def _label(self, observation: Any, env: Any) -> Any:
            self._tick()
            return expert.label(observation, env)

        def _label_batch(self, observations: Any) -> Any:
            self._tick()
            return expert.label_batch(observations)

    return _Signal()


def wait_for_file(path: Path, timeout: float = 60.0, running: Any = None) -> str | None:
    """The contents of ``path`` once it exists (polling).

    With ``running`` (a ``threading.Event`` set while the run that writes the file goes on),
    the wait lasts exactly as long as that run, however slow a loaded machine makes it, and
    returns None if the run ended without writing the file (the test's own assertions then say
    what went wrong); without it, AssertionError after ``timeout`` seconds.
    """
    import time

    deadline = time.monotonic() + timeout
    while running.is_set() if running is not None else time.monotonic() < deadline:
        if path.exists():
            text = path.read_text(encoding="utf-8")
            if text:
                return text
        time.sleep(0.01)
    if running is not None:
        return None
    raise AssertionError(f"{path} did not appear within {timeout} s")


def blobs_graph(rng: np.random.Generator, n: int = 600, noise: float = 1.0):
    """A 3-class graph: points in labelled regions, features the label's one-hot plus noise,
    each point linked to its 6 nearest (what the structured-prediction tests learn on)."""
    from scipy.spatial import cKDTree

    from dagger_gym.structured import Graph

    points = rng.uniform(size=(n, 2))
    labels = (np.floor(points[:, 0] * 3) + 3 * np.floor(points[:, 1] * 2)).astype(int) % 3
    features = np.eye(3)[labels] + rng.normal(scale=noise, size=(n, 3))
    _, neighbours = cKDTree(points).query(points, 7)
    return Graph.from_neighbours(features.astype(np.float32), neighbours[:, 1:], 3, labels)


@contextlib.contextmanager
def simulated_cluster(head_cpus: int, node_cpus: list[int]) -> Iterator[Any]:
    """Ray's simulated multi-node cluster on loopback, connected to and torn down after use."""
    import ray
    from ray.cluster_utils import Cluster

    if ray.is_initialized():
        ray.shutdown()
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": head_cpus})
    for cpus in node_cpus:
        cluster.add_node(num_cpus=cpus)
    ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False)
    cluster.wait_for_nodes()
    try:
        yield cluster
    finally:
        ray.shutdown()
        cluster.shutdown()
