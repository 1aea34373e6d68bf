"""N karts stepped by one numpy call: a Gymnasium ``VectorEnv`` and an SB3 ``VecEnv`` over it.

``gymnasium.make_vec("DaggerGym/Kart-v0", num_envs=N, vectorization_mode="vector_entry_point")``
builds :class:`KartVectorEnv`; ``KartVecEnv(that)`` (or :meth:`KartVecEnv.make`) is the same
karts behind SB3's ``VecEnv`` API, so that the trainers use it unchanged: reset infos in
``reset_infos``, ``env_method("expert_action" | "get_state" | "set_state" | "reset",
indices=...)``, ``get_attr("spec")`` (the single env's spec, from which the trainers build their
evaluation env), ``env_is_wrapped``, ``seed``. Its envs are not wrapped in ``QueryExpert``, so the
trainers label through ``env_method("expert_action")``, which reads one batched pure-pursuit
computation per step. Kart ``i`` reset with seed ``s + i`` follows exactly the trajectory of a
single ``KartEnv`` reset with that seed, automatic resets included (same-step autoreset).
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Iterable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space
from stable_baselines3.common.vec_env import VecEnv

from dagger_gym.envs.cloning import GENERATOR_KEY, generator_state
from dagger_gym.envs.kart.env import KartEnv, build_race
from dagger_gym.info_keys import TASK_METRICS_KEY

__all__ = ["KartVecEnv", "KartVectorEnv"]

KART_ID = "DaggerGym/Kart-v0"


class KartVectorEnv(gym.vector.VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """``num_envs`` karts on one track, stepped together (same-step autoreset).

    Args:
        num_envs: How many karts.
        render_mode: ``"rgb_array"`` (``render()`` returns one frame per kart) or None.
        max_episode_steps: A time limit on top of ``max_steps``, as ``gymnasium.make``'s
            ``TimeLimit`` adds to a single kart (``gymnasium.make_vec`` passes the registered
            one); None for none.
        **kwargs: ``KartEnv``'s arguments (the track, image, rules), the same for every kart.

    Raises:
        ValueError: For a bad ``num_envs``, ``render_mode`` or ``max_episode_steps``.
    """

    metadata: dict[str, Any] = {
        "render_modes": ["rgb_array"],
        "render_fps": 5,
        "autoreset_mode": AutoresetMode.SAME_STEP,
    }

    def __init__(
        self,
        num_envs: int,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        **kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or int(num_envs) < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}.")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"The batched kart renders 'rgb_array' or None, got {render_mode!r}.")
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, (int, np.integer))
            or max_episode_steps < 1
        ):
            raise ValueError(
                f"max_episode_steps must be None or a positive integer, got {max_episode_steps!r}."
            )
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.env_kwargs = dict(kwargs)
        single = KartEnv(**kwargs)  # checks the arguments and gives the spaces
        rules = {key: value for key, value in kwargs.items() if key != "discrete_steering"}
        self.race = build_race(self.num_envs, **rules)
        self.track = self.race.track
        self.single_observation_space = single.observation_space
        self.steering_actions = single.steering_actions
        self.single_action_space = single.action_space
        self.observation_space = batch_space(single.observation_space, self.num_envs)
        self.action_space = batch_space(single.action_space, self.num_envs)
        self.rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self.returns = np.zeros(self.num_envs)
        self.started_at = np.zeros(self.num_envs)
        self._expert: np.ndarray | None = None
        self.final_infos: dict[int, dict[str, Any]] = {}
        """The last step's finished karts: index -> the info of their episode's last step."""
        self._renderer: Any = None

    def start(self, karts: Iterable[int], seeds: Iterable[int | None]) -> None:
        """Start the episodes of ``karts``, reseeding those given a seed (an int)."""
        for kart, seed in zip(karts, seeds, strict=True):
            if seed is not None or self.rngs[kart] is None:
                self.rngs[kart] = seeding.np_random(seed)[0]
            self.race.start(kart, self.rngs[kart])  # type: ignore[arg-type]
            self.returns[kart] = 0.0
            self.started_at[kart] = time.perf_counter()
        self._expert = None

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start every kart's episode; an int seed gives kart ``i`` the seed ``seed + i``.

        Raises:
            ValueError: For a seed list of the wrong length, or any option.
        """
        if options:
            raise ValueError(f"Kart takes no reset options, got {sorted(options)}.")
        if seed is None or isinstance(seed, (int, np.integer)):
            seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"Give one seed per kart ({self.num_envs}), got {len(seeds)}.")
        self.start(range(self.num_envs), seeds)
        n = self.num_envs
        infos = {
            "falls": np.zeros(n, np.int64),
            "fell": np.zeros(n, bool),
            "lap_fraction": np.zeros(n),
        }
        return self.race.observe(), self._with_masks(infos)

    def _with_masks(self, infos: dict[str, Any]) -> dict[str, Any]:
        mask = np.ones(self.num_envs, dtype=bool)
        return {**infos, **{f"_{key}": mask for key in list(infos)}}

    def advance(self, actions: np.ndarray) -> tuple[np.ndarray, ...]:
        """Step every kart and restart the finished ones (the core shared with the SB3 VecEnv).

        Returns:
            ``observations`` (after the automatic resets), ``rewards``, ``fell``,
            ``terminated``, ``truncated``, ``ended`` (indices of the finished karts) and
            ``final_observations`` (theirs, before the reset).
        """
        self.race.require_started()
        steering = self.steering_actions.steering(actions, self.num_envs)
        rewards, fell, terminated, truncated = self.race.step(steering)
        if self.max_episode_steps is not None:
            # TimeLimit's rule: the limit truncates even an episode that terminates there.
            truncated = truncated | (self.race.steps >= self.max_episode_steps)
        self.returns += rewards
        observations = self.race.observe()
        ended = np.flatnonzero(terminated | truncated)
        final_observations = observations[ended]
        if ended.size:
            self.final_infos = {int(k): self._episode_info(int(k)) for k in ended}
            self.start(ended.tolist(), [None] * ended.size)
            race = self.race
            observations[ended] = race.camera.images(race.positions[ended], race.headings[ended])
        self._expert = None
        return observations, rewards, fell, terminated, truncated, ended, final_observations

    def _episode_info(self, kart: int) -> dict[str, Any]:
        race = self.race
        return {
            "falls": int(race.falls[kart]),
            "lap_fraction": race.lap_fraction(kart),
            TASK_METRICS_KEY: race.task_metrics(kart),
            "episode": {
                "r": float(self.returns[kart]),
                "l": int(race.steps[kart]),
                "t": round(time.perf_counter() - self.started_at[kart], 6),
            },
        }

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every kart; a finished kart's ``final_obs``/``final_info`` are in ``infos``."""
        observations, rewards, fell, terminated, truncated, ended, finals = self.advance(actions)
        infos = self._with_masks(
            {"falls": self.race.falls.copy(), "fell": fell, "lap_fraction": self.lap_fractions()}
        )
        for row, kart in enumerate(ended.tolist()):
            final_info = {**self.final_infos[kart], "fell": bool(fell[kart])}
            infos = self._add_info(
                infos, {"final_obs": finals[row], "final_info": final_info}, kart
            )
        return observations, rewards, terminated, truncated, infos

    def lap_fractions(self) -> np.ndarray:
        """Every kart's fraction of a lap covered."""
        return self.race.progress / self.track.n_samples

    def expert_actions(self) -> np.ndarray:
        """The expert's actions, shape (N, 1) (or (N,) with ``discrete_steering``), once a step."""
        self.race.require_started()
        if self._expert is None:
            self._expert = self.steering_actions.actions(self.race.expert_actions())
        return self._expert

    def get_state(self, kart: int) -> dict[str, Any]:
        """Kart ``kart``'s state, in the format of ``KartEnv.get_state`` (interchangeable)."""
        rng = self.rngs[kart]
        return {
            "kart": self.race.get_kart(kart),
            "done": not bool(self.race.started[kart]),
            GENERATOR_KEY: None if rng is None else generator_state(rng),
        }

    def set_state(self, kart: int, state: dict[str, Any]) -> None:
        """Restore kart ``kart`` from a ``get_state`` of this env or of a ``KartEnv``.

        Raises:
            ValueError: If the state does not fit.
        """
        if not isinstance(state, dict) or set(state) != {"kart", "done", GENERATOR_KEY}:
            raise ValueError("set_state() takes a dict returned by get_state() of a Kart env.")
        self.race.set_kart(kart, state["kart"])
        if state[GENERATOR_KEY] is not None:
            rng = self.rngs[kart] or seeding.np_random(0)[0]
            rng.bit_generator.state = copy.deepcopy(state[GENERATOR_KEY])
            self.rngs[kart] = rng
        self._expert = None

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One frame per kart (``"rgb_array"``), else None."""
        if self.render_mode is None:
            return None
        from dagger_gym.envs.kart.render import KartRenderer

        if self._renderer is None:
            self._renderer = KartRenderer(self.track, self.race.camera)
        images = self.race.observe()
        race = self.race
        return tuple(
            self._renderer.frame(
                race.positions[k],
                race.headings[k],
                images[k],
                int(race.falls[k]),
                race.lap_fraction(k),
            )
            for k in range(self.num_envs)
        )


class _KartView:
    """What ``get_attr``/``env_method`` reach for kart ``index`` of a :class:`KartVecEnv`."""

    def __init__(self, venv: KartVecEnv, index: int) -> None:
        self._venv, self._index = venv, index

    @property
    def spec(self) -> gym.envs.registration.EnvSpec:
        return self._venv.single_spec

    @property
    def render_mode(self) -> str | None:
        return self._venv.karts.render_mode

    @property
    def np_random(self) -> np.random.Generator | None:
        return self._venv.karts.rngs[self._index]

    def expert_action(self) -> np.ndarray:
        return self._venv.karts.expert_actions()[self._index]

    def get_state(self) -> dict[str, Any]:
        return self._venv.karts.get_state(self._index)

    def set_state(self, state: dict[str, Any]) -> None:
        self._venv.karts.set_state(self._index, state)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if options:
            raise ValueError(f"Kart takes no reset options, got {sorted(options)}.")
        karts = self._venv.karts
        karts.start([self._index], [seed])
        race, k = karts.race, self._index
        image = race.camera.images(race.positions[k : k + 1], race.headings[k : k + 1])[0]
        return image, {"falls": 0, "fell": False, "lap_fraction": 0.0}


class KartVecEnv(VecEnv):
    """SB3's ``VecEnv`` over a :class:`KartVectorEnv`, for SB3 algorithms and the trainers.

    Args:
        karts: The batched env (``gymnasium.make_vec(..., vectorization_mode=
            "vector_entry_point").unwrapped``, or built by :meth:`make`).
    """

    def __init__(self, karts: KartVectorEnv) -> None:
        karts = karts.unwrapped if hasattr(karts, "unwrapped") else karts
        if not isinstance(karts, KartVectorEnv):
            raise TypeError(f"KartVecEnv wraps a KartVectorEnv, got {type(karts).__name__}.")
        self.karts = karts
        self.single_spec = _single_spec(karts.env_kwargs, karts.max_episode_steps)
        self._views = [_KartView(self, i) for i in range(karts.num_envs)]
        self._actions: np.ndarray | None = None
        super().__init__(karts.num_envs, karts.single_observation_space, karts.single_action_space)

    @classmethod
    def make(cls, n_envs: int, **kwargs: Any) -> KartVecEnv:
        """``n_envs`` karts built with ``KartEnv``'s arguments."""
        return cls(KartVectorEnv(n_envs, **kwargs))

    def reset(self) -> np.ndarray:
        """Start every kart (with the seeds given to ``seed()``, if any)."""
        self.karts.start(range(self.num_envs), self._seeds)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{"falls": 0, "fell": False, "lap_fraction": 0.0} for _ in self._views]
        return self.karts.race.observe()

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions for :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Step every kart; a finished one restarts (last image: ``terminal_observation``)."""
        observations, rewards, fell, terminated, truncated, ended, finals = self.karts.advance(
            self._actions
        )
        race = self.karts.race
        falls, fractions = race.falls.tolist(), self.karts.lap_fractions().tolist()
        infos = [
            {"falls": f, "fell": b, "lap_fraction": p, "TimeLimit.truncated": False}
            for f, b, p in zip(falls, fell.tolist(), fractions, strict=True)
        ]
        for row, kart in enumerate(ended.tolist()):
            info = {**self.karts.final_infos[kart], "fell": bool(fell[kart])}
            info["TimeLimit.truncated"] = bool(truncated[kart] and not terminated[kart])
            info["terminal_observation"] = finals[row]
            infos[kart] = info
            self.reset_infos[kart] = {"falls": 0, "fell": False, "lap_fraction": 0.0}
        return observations, rewards.astype(np.float32), terminated | truncated, infos

    def close(self) -> None:
        """Nothing to release."""

    def _indices(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, (int, np.integer)):
            return [int(indices)]
        return [int(i) for i in indices]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """An attribute of each kart: ``spec``, ``render_mode``, ``np_random``, ..."""
        return [getattr(self._views[i], attr_name) for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute on the kart views (the race's state is not reachable this way)."""
        for i in self._indices(indices):
            setattr(self._views[i], attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
    ) -> list[Any]:
        """Call ``expert_action``, ``get_state``, ``set_state`` or ``reset`` on each kart."""
        return [
            getattr(self._views[i], method_name)(*method_args, **method_kwargs)
            for i in self._indices(indices)
        ]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: Any = None) -> list[bool]:
        """No kart is wrapped (no ``Monitor``, no ``QueryExpert``): the trainers label."""
        return [False] * len(self._indices(indices))

    def get_images(self) -> list[np.ndarray]:
        """One rendered frame per kart (``render_mode="rgb_array"``)."""
        frames = self.karts.render()
        return [] if frames is None else list(frames)


def _single_spec(
    kwargs: dict[str, Any], max_episode_steps: int | None
) -> gym.envs.registration.EnvSpec | None:
    """The single kart's spec, with the batch's arguments (for the trainers' evaluation env).

    Its ``max_episode_steps`` is the batch's time limit, or the registered one without.
    """
    if KART_ID not in gym.registry:
        return None
    registered = gym.spec(KART_ID)
    limit = registered.max_episode_steps if max_episode_steps is None else max_episode_steps
    return dataclasses.replace(registered, kwargs=dict(kwargs), max_episode_steps=limit)
