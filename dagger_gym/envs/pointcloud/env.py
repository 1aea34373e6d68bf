"""3D point-cloud labelling as inference, one node at a time: ``DaggerGym/PointCloud-v0``."""

from __future__ import annotations

import copy
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dagger_gym.envs.arguments import check_integer
from dagger_gym.envs.cloning import GENERATOR_KEY, generator_state, restore_generator_state
from dagger_gym.envs.pointcloud.features import FEATURE_NAMES
from dagger_gym.envs.pointcloud.scene import CLASSES
from dagger_gym.envs.pointcloud.scenes import ScanGraph, check_split, scene_graph
from dagger_gym.info_keys import TASK_METRICS_KEY
from dagger_gym.structured.metrics import scores

__all__ = ["N_CLASSES", "PointCloudEnv"]

N_CLASSES = len(CLASSES)
"""Vegetation, wire, pole, ground, facade."""
HEIGHT_BOUND = 100.0
"""The observation space's bound on ``height_above_ground`` (m; a scan reaches 40 m)."""
_STATE_KEYS = {"scene", "order", "pass", "position", "done", "previous", "current", GENERATOR_KEY}


def _label(action: Any) -> int:
    array = np.asarray(action)
    if array.size != 1 or array.dtype.kind not in "iu":
        raise ValueError(
            f"An action is one class index 0..{N_CLASSES - 1} (Discrete({N_CLASSES})), got "
            f"{action!r}; pass an int such as env.action_space.sample()."
        )
    label = int(array.reshape(()))
    if not 0 <= label < N_CLASSES:
        raise ValueError(f"An action is a class index 0..{N_CLASSES - 1}, got {label}.")
    return label


class PointCloudEnv(gym.Env[np.ndarray, np.int64]):
    """Label every point of a lidar scan, pass after pass, seeing the neighbours' last labels.

    ## Description

    The 3D point-cloud task of reference §4.2 and Table 1 (Ross, Munoz, Hebert & Bagnell, CVPR
    2011, on VMR-Oakland, Munoz et al. 2009), as a sequence of decisions so that the project's
    trainers (DAgger, SEARN, SMILe, BC) and the zoo apply unchanged. An episode is inference on
    one scene: ``n_passes`` passes over its points, each in a random order; a step labels one
    point. The point's observation is its features and the mean of its neighbours' labels from
    the previous pass (one-hots; uniform before the first pass has ended), so the labels are
    the messages of a mean-field inference machine whose classifier is the policy. A policy
    trained on true neighbour labels (BC) meets its own mistakes at test time; DAgger trains on
    them (Algorithm 4.2). Scenes come from :mod:`dagger_gym.envs.pointcloud.scene` and
    :mod:`~dagger_gym.envs.pointcloud.lidar`; the batched machines of
    :mod:`dagger_gym.structured` run the same graphs (:func:`~.scenes.scene_graph`) a whole pass
    at a time, which is what 10^5-point scenes need.

    ## Action Space

    ``Discrete(5)``: the point's class: 0 vegetation, 1 wire, 2 pole, 3 ground, 4 facade.

    ## Observation Space

    ``Box(low, high, (16,), float32)``: the point's 11 features
    (:data:`~dagger_gym.envs.pointcloud.features.FEATURE_NAMES`: at 10 and 30 neighbours, the
    local covariance's normalised eigenvalues and the vertical components of its normal and
    tangent, all in [0, 1]; the height above the ground estimate, in [-100, 100] m), then the
    share of each class among its neighbours' labels in the previous pass.

    ## Rewards

    1 for a correct label in the last pass, 0 otherwise (earlier passes only build context), so
    an episode's return is the number of points the final labelling gets right.
    ``info["cost"] = 1 - reward`` in the last pass, 0 before.

    ## Starting State

    A scene of the split: ``reset(seed=s)`` seeds ``np_random``, which draws the scene among
    the split's first ``n_scenes`` and the order of every pass; ``reset(options={"scene": i})``
    picks scene ``i``.

    ## Episode End

    Terminated after the last point of the last pass (``n_passes * n_points`` steps). The last
    ``info`` holds ``task_metrics``: ``accuracy``, ``macro_f1`` and ``micro_f1`` of the final
    labels (``weight``: the points). Every ``info`` holds ``pass`` and ``node`` (of the point
    whose observation is returned) and ``correct_label``.

    ## Arguments

    - ``split``: ``"train"``, ``"val"`` or ``"test"``, disjoint ranges of scene seeds.
    - ``n_scenes``: scenes of the split that ``reset`` draws from (default 20).
    - ``n_points``: lidar returns per scene (default 2,000: one Python step per point; the
      batched machines use 20,000). The id registers no step limit: an episode ends by itself.
    - ``n_passes``: passes over the scene (default 3).
    - ``k``: neighbours per point (default 8).
    - ``render_mode``: ``"rgb_array"`` draws the scan in 3D, truth beside the labels so far.

    ``env.unwrapped.expert_action()`` is the current point's true class; ``graph`` the scene's
    labelled graph; ``get_state``/``set_state`` clone the episode.

    ## Version History

    - v0: Initial version.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 4}
    task_metric_keys: tuple[str, ...] = ("accuracy", "macro_f1", "micro_f1", "weight")
    """The keys of ``info["task_metrics"]`` at an episode's end."""
    smoke_test_kwargs: ClassVar[dict[str, Any]] = {"n_points": 300, "n_passes": 2, "n_scenes": 2}
    """Short episodes for the registry-wide tests."""

    def __init__(
        self,
        split: str = "train",
        n_scenes: int = 20,
        n_points: int = 2000,
        n_passes: int = 3,
        k: int = 8,
        render_mode: Literal["rgb_array"] | None = None,
    ) -> None:
        """Create the env; see the class docstring's Arguments section."""
        self.split = check_split(split)
        self.n_scenes = check_integer("n_scenes", n_scenes, minimum=1)
        self.n_points = check_integer("n_points", n_points, minimum=50)
        self.n_passes = check_integer("n_passes", n_passes, minimum=1)
        self.k = check_integer("k", k, minimum=1)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}.")
        self.render_mode = render_mode
        first = self._load(0)
        if first.graph.features.shape[1] != len(FEATURE_NAMES):
            raise RuntimeError("the scene's features do not match FEATURE_NAMES.")
        # Shares and direction components lie in [0, 1]; the height within +-HEIGHT_BOUND m.
        low = np.array(
            [-HEIGHT_BOUND if n == "height_above_ground" else 0.0 for n in FEATURE_NAMES]
        )
        high = np.array(
            [HEIGHT_BOUND if n == "height_above_ground" else 1.0 for n in FEATURE_NAMES]
        )
        self.action_space = spaces.Discrete(N_CLASSES)
        self._low = np.concatenate([low, np.zeros(N_CLASSES)]).astype(np.float32)
        self._high = np.concatenate([high, np.ones(N_CLASSES)]).astype(np.float32)
        self.observation_space = spaces.Box(self._low, self._high, dtype=np.float32)
        self._scene: int | None = None
        self._scan: ScanGraph = first
        self._order = np.zeros(0, np.int64)
        self._pass = 0
        self._position = 0
        self._done = False
        self._previous = np.full(self.n_points, -1, np.int64)
        self._current = np.full(self.n_points, -1, np.int64)
        self._context = np.zeros((self.n_points, N_CLASSES), np.float32)

    def _load(self, scene: int) -> ScanGraph:
        return scene_graph(self.split, scene, self.n_points, self.k)

    @property
    def graph(self) -> Any:
        """The current scene's labelled :class:`~dagger_gym.structured.Graph`."""
        return self._scan.graph

    @property
    def points(self) -> np.ndarray:
        """The current scene's points, ``(n_points, 3)``."""
        return self._scan.points

    # ------------------------------------------------------------------ context
    def _begin_pass(self) -> None:
        """The neighbours' label shares from the last pass (uniform before any)."""
        graph = self._scan.graph
        if self._pass == 0:
            self._context = np.full((self.n_points, N_CLASSES), 1.0 / N_CLASSES, np.float32)
            return
        counts = np.zeros((self.n_points, N_CLASSES), np.float32)
        np.add.at(counts, (graph.dst, self._previous[graph.src]), 1.0)
        total = counts.sum(axis=1, keepdims=True)
        uniform = np.full_like(counts, 1.0 / N_CLASSES)
        self._context = np.where(total > 0, counts / np.maximum(total, 1.0), uniform)

    def _node(self) -> int:
        return int(self._order[self._pass, min(self._position, self.n_points - 1)])

    def _observation(self) -> np.ndarray:
        node = self._node()
        observation = np.concatenate([self._scan.graph.features[node], self._context[node]])
        return np.clip(observation, self._low, self._high)

    def _info(self) -> dict[str, Any]:
        node = self._node()
        assert self._scan.graph.labels is not None
        return {
            "pass": self._pass,
            "node": node,
            "correct_label": int(self._scan.graph.labels[node]),
        }

    # ------------------------------------------------------------------ episode
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start inference on a scene (``options={"scene": i}`` picks one)."""
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"scene"}
        if unknown:
            raise ValueError(f"Unknown reset option(s) {sorted(unknown)}; the only one is scene.")
        if "scene" in options:
            scene = check_integer("options['scene']", options["scene"], minimum=0)
        else:
            scene = int(self.np_random.integers(self.n_scenes))
        self._scene = scene
        self._scan = self._load(scene)
        self._order = np.stack(
            [self.np_random.permutation(self.n_points) for _ in range(self.n_passes)]
        )
        self._pass, self._position, self._done = 0, 0, False
        self._previous = np.full(self.n_points, -1, np.int64)
        self._current = np.full(self.n_points, -1, np.int64)
        self._begin_pass()
        return self._observation(), {**self._info(), "scene": scene}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Label the current point; after a pass's last point the next pass begins."""
        if self._scene is None or self._done:
            raise RuntimeError(
                "step() needs an episode in progress: call reset() first, and again after each "
                "episode's end."
            )
        label = _label(action)
        node = self._node()
        labels = self._scan.graph.labels
        assert labels is not None
        self._current[node] = label
        last_pass = self._pass == self.n_passes - 1
        correct = float(label == labels[node])
        reward = correct if last_pass else 0.0
        self._position += 1
        terminated = False
        extra: dict[str, Any] = {"cost": 1.0 - correct if last_pass else 0.0}
        if self._position == self.n_points:
            if last_pass:
                terminated, self._done = True, True
                result = scores(self._current, labels, N_CLASSES)
                extra[TASK_METRICS_KEY] = {
                    "accuracy": result["accuracy"],
                    "macro_f1": result["macro_f1"],
                    "micro_f1": result["micro_f1"],
                    "weight": float(self.n_points),
                }
            else:
                self._previous = self._current
                self._current = np.full(self.n_points, -1, np.int64)
                self._pass, self._position = self._pass + 1, 0
                self._begin_pass()
        return self._observation(), reward, terminated, False, {**self._info(), **extra}

    def expert_action(self) -> int:
        """The privileged expert: the true class of the point now observed."""
        if self._scene is None:
            raise RuntimeError("expert_action() needs an episode in progress: call reset() first.")
        return int(self._info()["correct_label"])

    # ------------------------------------------------------------------ cloning
    def get_state(self) -> dict[str, Any]:
        """A copy of everything that decides the episode's future, for :meth:`set_state`."""
        return copy.deepcopy(
            {
                "scene": self._scene,
                "order": self._order,
                "pass": self._pass,
                "position": self._position,
                "done": self._done,
                "previous": self._previous,
                "current": self._current,
                GENERATOR_KEY: generator_state(self.np_random),
            }
        )

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state` of an env built with the same arguments."""
        if not isinstance(state, dict) or set(state) != _STATE_KEYS:
            raise ValueError("set_state() takes a dict returned by PointCloudEnv.get_state().")
        fits = state["scene"] is None or (
            np.shape(state["previous"]) == (self.n_points,)
            and np.shape(state["order"]) == (self.n_passes, self.n_points)
        )
        if not fits:
            raise ValueError(
                "This state does not fit this env: restore states only into an env built with "
                "the same n_points and n_passes as the one that produced them."
            )
        restore_generator_state(self.np_random, state[GENERATOR_KEY])
        self._scene = state["scene"]
        if self._scene is not None:
            self._scan = self._load(int(self._scene))
        self._order = np.array(state["order"], dtype=np.int64)
        self._pass, self._position = int(state["pass"]), int(state["position"])
        self._done = bool(state["done"])
        self._previous = np.array(state["previous"], dtype=np.int64)
        self._current = np.array(state["current"], dtype=np.int64)
        if self._scene is not None:
            self._begin_pass()

    def render(self) -> np.ndarray | None:
        """The scan in 3D, truth beside the labels so far (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array":
            return None
        from dagger_gym.envs.pointcloud.render import draw_labelled_scan

        labels = self._scan.graph.labels
        assert labels is not None
        shown = self._current if self._scene is not None else np.full(self.n_points, -1)
        if self._scene is not None and self._pass > 0 and not self._done:
            shown = np.where(self._current >= 0, self._current, self._previous)
        title = (
            "no episode yet"
            if self._scene is None
            else f"scene {self._scene} ({self.split}), pass {self._pass + 1} of {self.n_passes}"
        )
        return draw_labelled_scan(self._scan.points, labels, shown, title)
