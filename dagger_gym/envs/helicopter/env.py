"""``DaggerGym/HelicopterHover-v0`` and ``DaggerGym/HelicopterFunnel-v0`` (reference §4.3)."""

from __future__ import annotations

import copy
import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dagger_gym.envs.cloning import GENERATOR_KEY, generator_state, restore_generator_state
from dagger_gym.envs.helicopter.dynamics import advance, orientation_observation
from dagger_gym.envs.helicopter.expert import expert_for_task, observed_linearization
from dagger_gym.envs.helicopter.render import HelicopterRenderer
from dagger_gym.envs.helicopter.sensors import OBSERVATIONS, Sensors, check_noise_scale
from dagger_gym.envs.helicopter.start import observation_size, reset_options, start_states
from dagger_gym.envs.helicopter.tasks import (
    FAILURE_STEP_COST,
    FUNNEL_REVOLUTION_TIME,
    MAX_ATTITUDE_ERROR,
    MAX_POSITION_ERROR,
    MAX_RATE_ERROR,
    MAX_VELOCITY_ERROR,
    HelicopterTask,
    make_task,
)
from dagger_gym.info_keys import TASK_METRICS_KEY

__all__ = ["ERROR_BOUNDS", "OBSERVATIONS", "HelicopterEnv", "check_noise_scale"]

ERROR_BOUNDS = np.array([MAX_VELOCITY_ERROR] * 3 + [MAX_POSITION_ERROR] * 3 + [MAX_RATE_ERROR] * 3)
"""Bounds on ``|obs[:9] - x_ref[:9]|``: velocity, position, rates."""
MIN_ATTITUDE_COSINE = math.cos(MAX_ATTITUDE_ERROR / 2)
"""``|<q, q_ref>|`` below this: the attitude is more than 30 degrees from the target's."""
_BOUNDS = ERROR_BOUNDS.tolist()


class HelicopterEnv(gym.Env[np.ndarray, np.ndarray]):
    """Hover a helicopter, or fly it through a nose-in funnel, with noise and control delay.

    ## Description

    The XCell Tempest hover model of the RL-competition simulator (Abbeel, Ganapathi & Ng 2005;
    :mod:`~dagger_gym.envs.helicopter.dynamics`), the benchmark of reference §4.3 (Figures 18,
    19): 0.1 s control steps integrated by 10 Euler substeps, coloured noise on the six body
    accelerations (latent: not observed), an optional constant wind and a control delay. Tasks
    (:mod:`~dagger_gym.envs.helicopter.tasks`): ``"hover"`` (``DaggerGym/HelicopterHover-v0``)
    holds the trim at the origin, heading north; ``"funnel"`` (``DaggerGym/HelicopterFunnel-v0``)
    circles (0, 0) nose-in while climbing 0.4 m/s and widening from 4 m by 0.4 m/s, one
    revolution in 15 s. ``target(t)`` gives the desired state and action at step t; the
    privileged ``expert_action()`` is LQR on the true model linearised about the target
    (time-varying along the funnel), ``linearize(t)`` that model.

    ## Action Space

    ``Box(-1, 1, (4,), float32)``: ``a0`` roll rate (p' gains 33.04 a0), ``a1`` pitch rate
    (q' gains -33.32 a1), ``a2`` yaw rate (r' gains 70.54 a2), ``a3`` collective (body z force
    -42.15 a3 m/s^2); clipped to [-1, 1]. With ``delay=k`` an action is applied k steps later.

    ## Observation Space

    ``Box(-inf, inf, (12 + 4 delay,), float64)``, the Markov state apart from the latent noise:
    ``[vn, ve, vd, pn, pe, pd, p, q, r, rx, ry, rz, pending...]``: NED velocity (m/s), NED
    position (m), body rates (rad/s), the attitude relative to the target's heading frame at this
    step (north for hover, the nose-in heading along the funnel) as a rotation vector (radians),
    then the ``delay`` actions sent and not yet applied, oldest (next applied) first. With
    ``observe_pending=False`` the pending actions are left out (``(12,)``): the state stays
    Markov inside the env (the expert still sees it whole) but the observation does not.
    ``observation="position_attitude"`` keeps only ``[pn, pe, pd, rx, ry, rz]`` (then the
    pending actions, if observed): realistic sensors, no velocities or rates.
    ``sensor_noise=s`` adds N(0, s^2) to every observed entry (m, rad; the pending actions
    are the controller's own and exact). The expert, the cost and the failure test read the
    true state in every case: the expert is privileged, so its cost is the same line L.

    ## Rewards

    ``-cost``, ``info["cost"]`` at each step: ``(x_{t+1} - x_ref[t+1])' Q (...) + (u_t -
    u_ref[t])' R (...)`` with Q the identity on the 12 state entries (0 on pending actions), R
    the identity on the 4 actions (``u_t`` after clipping). A failure costs
    ``FAILURE_STEP_COST`` (~1749, a state at every bound) times the steps left, this one
    included, as the competition's penalty does.

    ## Starting State

    The target's first state (the trim for hover), noise states zero, the pending actions the
    target's. ``reset(options={"t": t, "state": x})`` starts at step ``0 <= t < horizon``
    instead (the episode then runs its remaining ``horizon - t`` steps), from the observation
    ``x`` (the observation space's shape; hidden pending actions are the target's), noise
    states zero; ``{"t": t}`` alone starts at the target ``x_ref(t)``. This is the reference's
    exploration distribution nu_t (§4.3): states sampled around the desired trajectory.

    ## Episode End

    Terminated (a failure) when an error to the target passes the competition's bounds:
    20 m in position, 5 m/s in velocity (the Java simulator's ``MAX_VEL``; rlpy uses 10),
    4 pi rad/s in rates (per axis) or 30 degrees of attitude, checked after each 0.1 s step.
    Truncated after ``horizon`` steps (100 for hover, 150 for the funnel), which the ids
    register as ``max_episode_steps`` (a longer episode needs both: ``gymnasium.make(id,
    horizon=n, max_episode_steps=n)``); an episode started at step t (above) ends at the same
    step, ``horizon - t`` steps later. At the end
    ``info["task_metrics"] = {"cost": the episode's total cost, "failed": bool}``.

    ## Arguments

    - ``task``: ``"hover"`` or ``"funnel"`` (set by the id).
    - ``noise_scale`` (1.0): multiplies the noise's innovations; 0 makes it deterministic.
    - ``delay`` (0): control delay in steps.
    - ``wind`` ((0, 0)): constant wind (north, east), m/s.
    - ``horizon``: steps per episode.
    - ``revolution_time`` (15.0): the funnel's seconds per revolution (10: 1.5 times as fast;
      about 9 is the fastest with a trim near level flight).
    - ``observation`` (``"full"``): ``"full"`` or ``"position_attitude"`` (above).
    - ``sensor_noise`` (0.0): the standard deviation of the observation noise.
    - ``observe_pending`` (True): with a delay, whether the observation holds the pending
      actions. ``target(t)``, ``linearize(t)`` and ``cost_matrices()`` are in the
      observation's coordinates either way; hidden, ``linearize`` is the undelayed
      approximation of :func:`~dagger_gym.envs.helicopter.expert.observed_linearization`.
    - ``render_mode``: None or ``"rgb_array"`` (a 308 x 480 frame: titled top-down and side
      views with the target path, the helicopter's trail and its heading, a legend, the
      grid's spacing and the step).

    ``get_state()``/``set_state()`` clone the whole state, the random generator included.
    :class:`~dagger_gym.envs.helicopter.batch.HelicopterBatch` steps N helicopters in one numpy
    call with the same dynamics code.

    ## Version History

    - v0: Initial version.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 10}
    task_metric_keys: tuple[str, ...] = ("cost", "failed")
    """The keys of ``info["task_metrics"]`` at an episode's end."""
    smoke_test_kwargs: ClassVar[dict[str, Any]] = {}
    """Arguments for short episodes that need no external data (the registry-wide tests)."""

    def __init__(
        self,
        task: str = "hover",
        noise_scale: float = 1.0,
        delay: int = 0,
        wind: tuple[float, float] = (0.0, 0.0),
        horizon: int | None = None,
        observe_pending: bool = True,
        render_mode: str | None = None,
        observation: str = "full",
        sensor_noise: float = 0.0,
        revolution_time: float = FUNNEL_REVOLUTION_TIME,
    ) -> None:
        """Create the env; see the class docstring's Arguments section."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"The helicopter renders with render_mode='rgb_array' or None, got {render_mode!r}."
            )
        if not isinstance(observe_pending, (bool, np.bool_)):
            raise ValueError(f"observe_pending must be True or False, got {observe_pending!r}.")
        self.task: HelicopterTask = make_task(task, horizon, delay, wind, revolution_time)
        self.observe_pending = bool(observe_pending)
        self._observed = observation_size(self.task, self.observe_pending)
        self.sensors = Sensors(observation, sensor_noise, self._observed)
        self.observation, self.sensor_noise = observation, self.sensors.noise
        self.noise_scale = check_noise_scale(noise_scale)
        self.render_mode = render_mode
        self.horizon = self.task.horizon
        self.delay = self.task.delay
        self.expert = expert_for_task(self.task)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.sensors.size,), np.float64)
        self._renderer = HelicopterRenderer(self.task) if render_mode else None
        # Python lists: the per-step code runs on floats, far cheaper than tiny numpy calls.
        self._frames = self.task.frames.tolist()
        self._attitude = self.task.attitude_ref.tolist()
        self._x_ref = self.task.x_ref.tolist()
        self._u_ref = self.task.u_ref.tolist()
        self._state_weights = self.task.state_weights[:12].tolist()
        self._control_weights = self.task.control_weights.tolist()
        self._state: list[float] = []
        self._pending: list[list[float]] = []
        self._obs = np.zeros(self.task.size)
        self._t = 0
        self._done = True
        self._failed = False
        self._episode_cost = 0.0

    def _observe_values(self) -> list[float]:
        s = self._state
        fw, fz = self._frames[self._t]
        values = s[:9]
        values += orientation_observation(s[9], s[10], s[11], s[12], fw, fz)
        for action in self._pending:
            values += action
        return values

    def _observe(self) -> np.ndarray:
        return np.array(self._observe_values())

    def _cost(self, values: list[float], action: list[float], t: int) -> tuple[float, bool]:
        """The step's cost and whether it failed, on floats (pending actions weigh 0)."""
        errors = [v - r for v, r in zip(values[:12], self._x_ref[t], strict=False)]
        cost = sum([w * e * e for w, e in zip(self._state_weights, errors, strict=True)])
        cost += sum(
            [
                w * (a - r) ** 2
                for w, a, r in zip(self._control_weights, action, self._u_ref[t - 1], strict=True)
            ]
        )
        s, reference = self._state, self._attitude[t]
        alignment = abs(
            s[9] * reference[0] + s[10] * reference[1] + s[11] * reference[2] + s[12] * reference[3]
        )
        failed = alignment < MIN_ATTITUDE_COSINE or any(
            [abs(e) > b for e, b in zip(errors[:9], _BOUNDS, strict=True)]
        )
        if failed:
            cost = FAILURE_STEP_COST * (self.horizon - t + 1)
        return cost, failed

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at the target's first state, or at step t from a given state (nu_t, §4.3).

        Args:
            seed: Seeds the noise (Gymnasium's convention: once, at the first reset).
            options: ``{"t": t}`` starts at step ``0 <= t < horizon`` at the target
                ``x_ref(t)``; ``{"t": t, "state": x}`` from the state ``x`` in the full
                observation's coordinates (12 entries, then the pending actions if observed;
                with hidden pending actions, the target's are queued; with
                ``observation="position_attitude"`` still the whole body state, noise-free);
                ``t`` defaults to 0. Noise states start at zero either way.

        Raises:
            ValueError: For an unknown option, a step outside ``[0, horizon)`` or a state of the
                wrong shape or not finite.
        """
        super().reset(seed=seed)
        t, observation = reset_options(options, self.task, self.observe_pending)
        physical, pending = start_states(
            self.task, t, None if observation is None else observation[None], 1
        )
        self._state = physical[0].tolist()
        self._pending = pending[0].tolist()
        self._t = t
        self._done = False
        self._failed = False
        self._episode_cost = 0.0
        self._obs = self._observe()
        if self._renderer is not None:
            self._renderer.restart(self._state)
        return self._sense(), {}

    def _sense(self) -> np.ndarray:
        return self.sensors.read(self._obs, self.np_random)

    def _action(self, action: Any) -> list[float]:
        values = np.asarray(action, dtype=np.float64)
        if values.shape != (4,):
            raise ValueError(f"The action is 4 numbers in [-1, 1], got shape {values.shape}.")
        raw = values.tolist()
        if not all(map(math.isfinite, raw)):
            raise ValueError(f"The action must be finite, got {raw}.")
        return [min(max(v, -1.0), 1.0) for v in raw]

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply (or, with a delay, queue) ``action`` for 0.1 s.

        Raises:
            RuntimeError: Before reset or after the episode's end.
            ValueError: For an action that is not 4 finite numbers.
        """
        if self._done:
            raise RuntimeError("step() needs an episode in progress: call reset() first.")
        action = self._action(action)
        if self.delay:
            self._pending.append(action)
            applied = self._pending.pop(0)
        else:
            applied = action
        noise = self.np_random.standard_normal(6).tolist() if self.noise_scale else None
        self._state = advance(self._state, applied, noise, self.noise_scale, self.task.wind)
        t = self._t = self._t + 1
        values = self._observe_values()
        self._obs = np.array(values)
        cost, failed = self._cost(values, action, t)
        if self._renderer is not None:
            self._renderer.record(self._state)
        self._episode_cost += cost
        truncated = t >= self.horizon and not failed
        info: dict[str, Any] = {"cost": cost}
        if failed or truncated:
            self._done = True
            self._failed = failed
            info[TASK_METRICS_KEY] = {"cost": self._episode_cost, "failed": failed}
        return self._sense(), -cost, failed, truncated, info

    def expert_action(self) -> np.ndarray:
        """The LQR expert's action ``(4,)`` (float32) for the current state.

        The expert sees the Markov state (the pending actions too, observed or not). At the
        episode's end (a label for the last observation) the last step's gains are used.

        Raises:
            RuntimeError: Before the first reset.
        """
        if not self._state:
            raise RuntimeError("expert_action() needs an episode: call reset() first.")
        return self.expert.action(min(self._t, self.horizon - 1), self._obs).astype(np.float32)

    def _step_index(self, t: int | None, last: int, name: str) -> int:
        t = self._t if t is None else t
        if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or not 0 <= t <= last:
            raise ValueError(f"{name}(t) takes a step 0 <= t <= {last}, got {t!r}.")
        return int(t)

    def target(self, t: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(x_ref[t], u_ref[t])``: the desired observation and action at step ``t``.

        ``t`` defaults to the current step; at ``t = horizon`` the action is the last one.
        """
        t = self._step_index(t, self.horizon, "target")
        x_ref = np.array(self.task.x_ref[t, self.sensors.index])
        return x_ref, self.task.u_ref[min(t, self.horizon - 1)].copy()

    def linearize(self, t: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, c)``: the noise-free model about the target, ``x' ~ A x + B u + c``, at t.

        In the observation's coordinates. With a delay and ``observe_pending=False`` no linear
        model of the observation alone is exact; this is then the undelayed approximation (the
        control sent now treated as applied now, exact along the target) of
        :func:`~dagger_gym.envs.helicopter.expert.observed_linearization`. The expert does not
        use it: it is LQR on the exact model of the Markov state.
        """
        t = self._step_index(t, self.horizon - 1, "linearize")
        if not self.sensors.full:
            raise ValueError(
                f"observation={self.observation!r} sees no velocities or rates: no model of "
                "the observation alone is linear in it. Learn one from histories "
                "(dagger_gym.sysid's subspace identification), or use observation='full'."
            )
        A, B, c = observed_linearization(self.task, self.observe_pending)
        return A[t].copy(), B[t].copy(), c[t].copy()

    def cost_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Q, R)``: the step cost ``(x - x_ref)' Q (x - x_ref) + (u - u_ref)' R (u - u_ref)``.

        In the observation's coordinates (``Q`` is zero on pending actions), for controllers
        solved in a learned model (reference §4.3).
        """
        weights = self.task.state_weights[self.sensors.index]
        return np.diag(weights), np.diag(self.task.control_weights)

    def render(self) -> np.ndarray | None:
        """The frame ``(308, 480, 3)`` uint8 with ``render_mode="rgb_array"``, else None.

        Left: seen from above (north up, east right), right: seen from the south (altitude up,
        east right), each titled; the target path (grey), the target now (green ring), the
        helicopter's trail (orange) and the helicopter with its nose (red and black), named in
        the legend under them, with the grid's spacing and the step's bar.
        """
        if self._renderer is None:
            return None
        if not self._state:
            raise RuntimeError("render() needs an episode: call reset() first.")
        return self._renderer.frame(self._state, self._t)

    def get_state(self) -> dict[str, Any]:
        """A copy of everything that decides the env's future, for :meth:`set_state`."""
        return {
            "state": list(self._state),
            "pending": copy.deepcopy(self._pending),
            "t": self._t,
            "done": self._done,
            "failed": self._failed,
            "episode_cost": self._episode_cost,
            GENERATOR_KEY: generator_state(self.np_random),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state` (of this env or one built the same way).

        Raises:
            ValueError: If the state does not fit this env.
        """
        keys = {"state", "pending", "t", "done", "failed", "episode_cost", GENERATOR_KEY}
        if not isinstance(state, dict) or set(state) != keys:
            raise ValueError("set_state() takes a dict returned by HelicopterEnv.get_state().")
        if len(state["state"]) != 19 or len(state["pending"]) != self.delay:
            raise ValueError("This state comes from a helicopter with another delay.")
        restore_generator_state(self.np_random, state[GENERATOR_KEY])
        self._state = [float(v) for v in state["state"]]
        self._pending = copy.deepcopy(state["pending"])
        self._t = int(state["t"])
        self._done = bool(state["done"])
        self._failed = bool(state["failed"])
        self._episode_cost = float(state["episode_cost"])
        self._obs = self._observe()
        if self._renderer is not None:
            self._renderer.restart(self._state)
