"""gymnasium-robotics' Fetch arm tasks with experts and state cloning (``DaggerGym/Fetch*-v0``).

The ``DaggerGym/Fetch*-v0`` tasks are gymnasium-robotics' ``Fetch*-v4`` (the MuJoCo-bindings
versions) unchanged: the same model, dynamics, sparse reward and Dict observation, with what
every dagger-gym task adds (listed in ``docs/adding-a-task.md``): ``expert_action()`` (a
scripted phase expert reading the simulator's true state), ``get_state()``/``set_state()`` and
``info["task_metrics"]``. They serve the manipulation experiments of the reference's proposed
work (§5.5).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from dagger_gym.envs.cloning import GENERATOR_KEY, generator_state, restore_generator_state
from dagger_gym.envs.fetch.expert import pick_and_place_action, push_action, reach_action
from dagger_gym.envs.mujoco_gl import check_window, choose_mujoco_gl, offscreen_hint
from dagger_gym.info_keys import TASK_METRICS_KEY

choose_mujoco_gl()  # before MuJoCo is imported: EGL or OSMesa where there is no display

try:
    import mujoco
    from gymnasium_robotics.envs.fetch.pick_and_place import MujocoFetchPickAndPlaceEnv
    from gymnasium_robotics.envs.fetch.push import MujocoFetchPushEnv
    from gymnasium_robotics.envs.fetch.reach import MujocoFetchReachEnv
except ImportError as error:  # the optional extra is not installed
    raise ImportError(
        f"The DaggerGym/Fetch tasks run on MuJoCo and gymnasium-robotics, which are not installed "
        f'({error}); install them with: pip install "dagger-gym[mujoco]"'
    ) from error

__all__ = ["FetchPickAndPlaceEnv", "FetchPushEnv", "FetchReachEnv"]

_STATE_KEYS = frozenset({"physics", "kinematics", "goal", "steps", GENERATOR_KEY})
_KINEMATICS = ("xpos", "xquat", "site_xpos")
"""Positions the next step reads before it simulates: the mocap's start (``xpos``, ``xquat`` of
the welded gripper) and the sites the expert reads. After a step they are those of the last
physics substep, not of the state, so they are saved rather than recomputed."""
_FULL_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class _DaggerGymFetch:
    """What the three tasks add to gymnasium-robotics' Fetch env (mixed in before it).

    ## Episode End

    Like the original, the task never terminates; it is truncated after ``max_steps`` steps (50,
    the original's ``max_episode_steps``; the registered ids also carry ``max_episode_steps=50``
    so that trainers read the horizon from the spec). The env counts the steps itself so that the
    count is part of its snapshot and it knows the episode's end: the last step's ``info`` holds
    ``task_metrics = {"success": s}``, where ``s`` is ``info["is_success"]`` of that last step
    (1.0 if the achieved goal is within 5 cm of the desired goal at the end, as the
    gymnasium-robotics and HER evaluations count it), not "ever succeeded".

    ## Cloning

    ``get_state()`` holds MuJoCo's full integration state (``mj_getState`` with
    ``mjSTATE_INTEGRATION``: time, joint positions and velocities, actuator activations, the
    warm start, controls, applied forces, the mocap targets), the body and site positions the
    next step reads before simulating (gymnasium-robotics starts the mocap from the gripper's
    computed pose, one substep old), the goal, the step count and the random generator's
    state; that is everything the gymnasium-robotics env keeps that decides the future. A
    ``TimeLimit`` around it is outside the unwrapped env: use
    :class:`~dagger_gym.wrappers.CloneState` (as the trainers do) or
    :func:`~dagger_gym.envs.cloning.get_env_state` to save its counter too.

    ``pickle`` and ``copy.deepcopy`` carry that snapshot as well (gymnasium-robotics' own
    pickling rebuilds a fresh env from the constructor's arguments): a copy made mid-episode
    continues the episode, step for step as the original would.

    ## Rendering

    ``render_mode="human"`` opens a GLFW window: on a Linux machine without a display the
    constructor raises a ``RuntimeError`` saying so (GLFW would abort the process at the first
    frame). ``"rgb_array"`` renders offscreen: where ``MUJOCO_GL`` is unset and there is no
    display, importing this module sets it to ``egl`` (or ``osmesa``), see
    :mod:`dagger_gym.envs.mujoco_gl`.
    """

    _expert_kind = ""
    task_metric_keys: tuple[str, ...] = ("success",)
    """The keys of ``info["task_metrics"]`` at an episode's end."""
    smoke_test_kwargs: ClassVar[dict[str, Any]] = {}
    """Arguments for short episodes that need no external data (the registry-wide tests)."""
    # Declared for the type checker; gymnasium-robotics sets them.
    model: Any
    data: Any
    action_space: Any
    goal: np.ndarray
    np_random: np.random.Generator

    def __init__(self, max_steps: int = 50, **kwargs: Any) -> None:
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)):
            raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}.")
        if max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}.")
        check_window(kwargs.get("render_mode"))
        self.max_steps = int(max_steps)
        self._steps = 0
        self._started = False
        super().__init__(**kwargs)  # type: ignore[call-arg]
        self._arguments = {"max_steps": self.max_steps, **kwargs}

    def __getstate__(self) -> dict[str, Any]:
        """The constructor's arguments and, mid-episode, :meth:`get_state`'s snapshot."""
        return {
            "arguments": self._arguments,
            "episode": self.get_state() if self._started else None,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Rebuild the env from its arguments, then restore the episode (for pickle and copy)."""
        fresh = type(self)(**state["arguments"])
        self.__dict__.update(fresh.__dict__)
        if state["episode"] is not None:
            self.set_state(state["episode"])

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode: gymnasium-robotics' reset (a new goal, and block position)."""
        obs, info = super().reset(seed=seed, options=options)  # type: ignore[misc]
        self._steps = 0
        self._started = True
        return obs, info

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """One step of gymnasium-robotics' Fetch env; ``task_metrics`` at the episode's end.

        Raises:
            RuntimeError: Before the first reset.
            ValueError: If the action is not 4 finite numbers.
        """
        if not self._started:
            raise RuntimeError("step() needs an episode in progress: call reset() first.")
        self._check_action(action)
        obs, reward, terminated, truncated, info = super().step(action)  # type: ignore[misc]
        self._steps += 1
        truncated = bool(truncated) or self._steps >= self.max_steps
        if terminated or truncated:
            info[TASK_METRICS_KEY] = {"success": float(info["is_success"])}
        return obs, float(reward), bool(terminated), truncated, info

    def _check_action(self, action: Any) -> None:
        """Refuse what is not 4 finite numbers (NaN would fling the gripper across the table)."""
        try:
            values = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            values = np.full(1, np.nan)
        if values.shape != (4,) or not np.all(np.isfinite(values)):
            raise ValueError(
                f"The action must be 4 finite numbers (the action space is {self.action_space}), "
                f"got {action!r}."
            )

    def _site(self, name: str) -> np.ndarray:
        return self.data.site_xpos[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)]

    def _joint(self, name: str) -> float:
        joint = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name)
        return float(self.data.qpos[self.model.jnt_qposadr[joint]])

    def expert_action(self) -> np.ndarray:
        """The privileged scripted expert's action for the simulator's true state, in [-1, 1]^4.

        It reads the positions MuJoCo computed in the last physics substep, the ones the
        observation holds (they lag the state by a substep); :meth:`get_state` saves them.

        Raises:
            RuntimeError: Before the first reset.
        """
        if not self._started:
            raise RuntimeError("expert_action() needs an episode in progress: call reset() first.")
        gripper = self._site("robot0:grip").copy()
        if self._expert_kind == "reach":
            return reach_action(gripper, self.goal)
        block = self._site("object0").copy()
        if self._expert_kind == "push":
            return push_action(gripper, block, self.goal)
        fingers = self._joint("robot0:l_gripper_finger_joint")
        fingers += self._joint("robot0:r_gripper_finger_joint")
        return pick_and_place_action(gripper, block, fingers, self.goal)

    def _kinematics(self) -> tuple[np.ndarray, ...]:
        return tuple(getattr(self.data, name).copy() for name in _KINEMATICS)

    def _restore_kinematics(self, kinematics: tuple[np.ndarray, ...]) -> None:
        for name, values in zip(_KINEMATICS, kinematics, strict=True):
            getattr(self.data, name)[:] = values

    def render(self) -> np.ndarray | None:
        """gymnasium-robotics' frame, without changing the episode's future.

        Its render recomputes MuJoCo's positions (``mj_forward``), which the next step of the
        pick-and-place task reads (the fingers are free, so no step recomputes them): a
        rendered episode would drift from an unrendered one. The positions are put back.

        Raises:
            RuntimeError: Where MuJoCo cannot make an OpenGL context (imported with GLFW on a
                machine without a display), saying which ``MUJOCO_GL`` to set.
        """
        kinematics = self._kinematics()
        try:
            frame = super().render()  # type: ignore[misc]
        except mujoco.FatalError as error:
            hint = offscreen_hint()
            if hint is None:
                raise
            raise RuntimeError(hint) from error
        finally:
            self._restore_kinematics(kinematics)
        return frame

    def get_state(self) -> dict[str, Any]:
        """A snapshot of everything that decides the future, for :meth:`set_state`."""
        physics = np.empty(mujoco.mj_stateSize(self.model, _FULL_STATE))
        mujoco.mj_getState(self.model, self.data, physics, _FULL_STATE)
        return {
            "physics": physics,
            "kinematics": self._kinematics(),
            "goal": self.goal.copy(),
            "steps": (self._steps, self._started),
            GENERATOR_KEY: generator_state(self.np_random),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a snapshot from :meth:`get_state`; a snapshot may be restored many times.

        Raises:
            ValueError: If ``state`` is not a snapshot of this task.
        """
        if not isinstance(state, dict) or set(state) != _STATE_KEYS:
            raise ValueError(
                f"set_state() takes a dict returned by {type(self).__name__}.get_state()."
            )
        physics = np.asarray(state["physics"], dtype=np.float64)
        if physics.shape != (mujoco.mj_stateSize(self.model, _FULL_STATE),):
            raise ValueError(
                f"This state does not fit {type(self).__name__}: restore states only into the "
                "task they were taken from."
            )
        mujoco.mj_setState(self.model, self.data, physics, _FULL_STATE)
        mujoco.mj_forward(self.model, self.data)  # the rest consistent, for rendering
        self._restore_kinematics(state["kinematics"])
        self.goal = np.array(state["goal"], dtype=np.float64)
        self._steps, self._started = int(state["steps"][0]), bool(state["steps"][1])
        restore_generator_state(self.np_random, state[GENERATOR_KEY])


class FetchReachEnv(_DaggerGymFetch, MujocoFetchReachEnv):
    """``DaggerGym/FetchReach-v0``: move the gripper to a goal in the air (``FetchReach-v4``).

    ## Description

    gymnasium-robotics' FetchReach (Plappert et al., 2018): a 7-DoF Fetch arm, position-
    controlled through a mocap body, must bring its gripper within 5 cm of a goal sampled
    within 15 cm of its start. The fingers are blocked.

    ## Action Space

    ``Box(-1, 1, (4,), float32)``: the gripper's displacement (x, y, z, in units of 5 cm per
    step) and the fingers' command (ignored here).

    ## Observation Space

    gymnasium-robotics' ``Dict``: ``observation`` (10 floats: gripper position, fingers,
    velocities), ``achieved_goal`` (the gripper's position), ``desired_goal`` (the goal); use
    ``MultiInputPolicy``.

    ## Rewards

    The original's sparse reward: -1 per step until the goal is within 5 cm, then 0.

    The expert moves the gripper straight to the goal.

    ## Arguments

    ``max_steps`` (50), and gymnasium-robotics' own (``reward_type``, ``render_mode``, ``width``,
    ``height``...).

    ## Version History

    - v0: gymnasium-robotics 1.4.2's FetchReach-v4 (MuJoCo 3.11) with expert and cloning.
    """

    _expert_kind = "reach"


class FetchPushEnv(_DaggerGymFetch, MujocoFetchPushEnv):
    """``DaggerGym/FetchPush-v0``: push a block to a goal on the table (``FetchPush-v4``).

    ## Description

    gymnasium-robotics' FetchPush: the fingers are blocked; the arm must push a 5 cm block to
    within 5 cm of a goal on the table, both drawn within 15 cm of the gripper's start.

    ## Action Space

    ``Box(-1, 1, (4,), float32)``, as FetchReach's.

    ## Observation Space

    gymnasium-robotics' ``Dict``: ``observation`` (25 floats: gripper, block position, relative
    position, fingers, block rotation and velocities, gripper velocities), ``achieved_goal`` (the
    block's position), ``desired_goal``.

    ## Rewards

    The original's sparse reward: -1 per step until the block is within 5 cm of the goal.

    The expert gets behind the block on the line from the goal through it, lowers, pushes toward
    the goal, and re-aligns when the block turns off the line
    (:func:`~dagger_gym.envs.fetch.expert.push_action`).

    ## Version History

    - v0: gymnasium-robotics 1.4.2's FetchPush-v4 (MuJoCo 3.11) with expert and cloning.
    """

    _expert_kind = "push"


class FetchPickAndPlaceEnv(_DaggerGymFetch, MujocoFetchPickAndPlaceEnv):
    """``DaggerGym/FetchPickAndPlace-v0``: carry a block to a goal, maybe in the air (``-v4``).

    ## Description

    gymnasium-robotics' FetchPickAndPlace: the arm must grasp a 5 cm block and bring it within
    5 cm of a goal, on the table or (half of the episodes) up to 45 cm above it.

    ## Action Space

    ``Box(-1, 1, (4,), float32)``: the gripper's displacement and the fingers (+1 opens, -1
    closes).

    ## Observation Space

    As FetchPush's.

    ## Rewards

    The original's sparse reward: -1 per step until the block is within 5 cm of the goal.

    The expert approaches above the block, descends with the fingers open, grasps, lifts and
    carries the block to the goal, and holds it there
    (:func:`~dagger_gym.envs.fetch.expert.pick_and_place_action`).

    ## Version History

    - v0: gymnasium-robotics 1.4.2's FetchPickAndPlace-v4 (MuJoCo 3.11) with expert and cloning.
    """

    _expert_kind = "pick_and_place"
