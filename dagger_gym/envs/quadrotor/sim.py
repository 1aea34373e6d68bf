"""The quadrotor's simulation: one MjModel and MjData, stepped 10 times per control step.

The dynamics know nothing about the task: :class:`QuadrotorSim` sets the pose, applies
(collective thrust, body rates) through the rate loop, steps MuJoCo and reads the state and the
rangefinders back; ``get_state``/``set_state`` are ``mj_getState``/``mj_setState`` with
``mjSTATE_INTEGRATION`` (the full physics state).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dagger_gym.envs.mujoco_gl import choose_mujoco_gl
from dagger_gym.envs.quadrotor.control import RateController, rotation_matrix
from dagger_gym.envs.quadrotor.model import SUBSTEPS, build_mjcf

# The frames are numpy drawings; the choice is for MuJoCo renderers later in this process (a
# Fetch env's), which can no longer pick a backend once MuJoCo is imported.
choose_mujoco_gl()

try:
    import mujoco
except ImportError as error:  # the optional extra is not installed
    raise ImportError(
        f"The DaggerGym/Quadrotor* tasks run on MuJoCo, which is not installed ({error}); "
        'install it with: pip install "dagger-gym[mujoco]"'
    ) from error

__all__ = ["QuadrotorSim"]

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
_SENSOR_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


class QuadrotorSim:
    """The drone in MuJoCo, with its rate loop and an optional rangefinder fan.

    Args:
        n_rays: Rangefinders (0 for none).
        fan_angle: The fan's width, radians.
        n_trees: Tree slots (static cylinders placed by :meth:`place_trees`).
        tree_radius: The trees' radius, m.
    """

    def __init__(
        self, n_rays: int = 0, fan_angle: float = 0.0, n_trees: int = 0, tree_radius: float = 0.25
    ) -> None:
        """Compile the model."""
        self.model = mujoco.MjModel.from_xml_string(
            build_mjcf(n_rays, fan_angle, n_trees, tree_radius)
        )
        self.data = mujoco.MjData(self.model)
        self.n_rays = n_rays
        self.n_trees = n_trees
        self.rate_controller = RateController()
        self._tree_geoms = np.array(
            [
                mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, f"tree{k}")
                for k in range(n_trees)
            ],
            dtype=int,
        )
        self._state = np.empty(mujoco.mj_stateSize(self.model, _STATE))

    def place_trees(self, positions: np.ndarray) -> None:
        """Move the tree slots to ``positions`` (shape (n, 2), n <= n_trees); the rest far away."""
        geom_pos = self.model.geom_pos
        far = np.column_stack((np.zeros(self.n_trees), 1000.0 + 10.0 * np.arange(self.n_trees)))
        far[: len(positions)] = positions
        geom_pos[self._tree_geoms, :2] = far

    def tree_positions(self) -> np.ndarray:
        """The tree slots' positions, shape (n_trees, 2) (a copy)."""
        return self.model.geom_pos[self._tree_geoms, :2].copy()

    def reset(
        self,
        position: np.ndarray,
        velocity: np.ndarray | None = None,
        quaternion: np.ndarray | None = None,
        body_rates: np.ndarray | None = None,
    ) -> None:
        """Put the drone at a pose (world velocity, body rates), time 0, and compute sensors."""
        data = self.data
        mujoco.mj_resetData(self.model, data)
        data.qpos[:3] = position
        data.qpos[3:7] = (1.0, 0.0, 0.0, 0.0) if quaternion is None else quaternion
        data.qvel[:3] = 0.0 if velocity is None else velocity
        data.qvel[3:6] = 0.0 if body_rates is None else body_rates
        mujoco.mj_forward(self.model, data)

    def apply(self, thrust: float, rates: np.ndarray) -> None:
        """One control step: the rate loop sets the rotors, then 10 physics steps (0.02 s)."""
        data, model = self.data, self.model
        data.ctrl[:] = self.rate_controller.rotor_thrusts(thrust, rates, data.qvel[3:6])
        # Sensors are computed once, at the end of the control step, not at every substep.
        model.opt.disableflags |= _SENSOR_OFF
        mujoco.mj_step(model, data, nstep=SUBSTEPS)
        model.opt.disableflags &= ~_SENSOR_OFF
        if self.n_rays:
            mujoco.mj_kinematics(model, data)
            mujoco.mj_sensorPos(model, data)

    @property
    def position(self) -> np.ndarray:
        """World position, m (a view)."""
        return self.data.qpos[:3]

    @property
    def velocity(self) -> np.ndarray:
        """World velocity, m/s (a view)."""
        return self.data.qvel[:3]

    @property
    def body_rates(self) -> np.ndarray:
        """Body angular velocity, rad/s (a view)."""
        return self.data.qvel[3:6]

    def rotation(self) -> np.ndarray:
        """Body-to-world rotation, shape (3, 3)."""
        return rotation_matrix(self.data.qpos[3:7])

    def ranges(self) -> np.ndarray:
        """The rangefinders' distances, m; -1 where a ray hits nothing (a view)."""
        return self.data.sensordata[: self.n_rays]

    def get_state(self) -> dict[str, Any]:
        """The full physics state (``mjSTATE_INTEGRATION``) and the tree positions."""
        mujoco.mj_getState(self.model, self.data, self._state, _STATE)
        return {"physics": self._state.copy(), "trees": self.tree_positions()}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore :meth:`get_state`'s snapshot and recompute the derived quantities and sensors.

        Raises:
            ValueError: If the snapshot is of another model.
        """
        physics = np.asarray(state["physics"], dtype=float)
        trees = np.asarray(state["trees"], dtype=float)
        if physics.shape != self._state.shape or trees.shape != (self.n_trees, 2):
            raise ValueError(
                "The state's physics or trees do not fit this quadrotor model; restore states "
                "only into an env built with the same arguments."
            )
        self.place_trees(trees)
        mujoco.mj_setState(self.model, self.data, physics, _STATE)
        mujoco.mj_forward(self.model, self.data)
