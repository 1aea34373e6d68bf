"""Observation experts for Gymnasium's classic-control tasks.

Each expert is a closed-form control law on the observation alone (vectorised numpy, no access
to the env), so it labels any batch of states a learner visits, in any process: the queryable
expert pi* that DAgger's reduction needs (reference §3.3, Algorithm 4.1). The table of which
expert labels which task is :mod:`dagger_gym.experts.registry`; this module only defines them.

The returns quoted in the docstrings are means over 100 episodes seeded 0..99 (unless a docstring
says otherwise), measured with ``gymnasium.make(env_id)`` and its default time limit.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from dagger_gym.experts.base import Expert

__all__ = [
    "AcrobotExpert",
    "CartPoleExpert",
    "MountainCarContinuousExpert",
    "MountainCarExpert",
    "PendulumExpert",
    "discrete_lqr_gain",
]


def _as_batch(observations: Any, size: int, task: str) -> np.ndarray:
    """The observations as a float64 array of shape ``(batch, size)``."""
    batch = np.asarray(observations, dtype=np.float64)
    if batch.ndim == 1:
        batch = batch[None]
    if batch.ndim != 2 or batch.shape[1] != size:
        raise ValueError(
            f"The {task} expert expects observations of shape (batch, {size}), got "
            f"{batch.shape}; pass the observations of {task} as the env returns them."
        )
    return batch


def discrete_lqr_gain(
    a: np.ndarray,
    b: np.ndarray,
    q: np.ndarray,
    r: np.ndarray,
    max_iterations: int = 10_000,
    tolerance: float = 1e-10,
) -> np.ndarray:
    """The infinite-horizon discrete LQR gain ``K`` (control ``u = -K x``) for ``x' = A x + B u``.

    Iterates the discrete Riccati equation ``P <- Q + A'P(A - BK)``, ``K = (R + B'PB)^-1 B'PA``
    until ``P`` stops changing.

    Args:
        a: The state matrix ``A``, shape ``(n, n)``.
        b: The input matrix ``B``, shape ``(n, m)``.
        q: The state cost ``Q``, shape ``(n, n)``, positive semi-definite.
        r: The control cost ``R``, shape ``(m, m)``, positive definite.
        max_iterations: A bound on the Riccati iterations.
        tolerance: The largest change of ``P`` (max-norm) counted as converged.

    Returns:
        The gain ``K``, shape ``(m, n)``.

    Raises:
        ValueError: If the iteration does not converge (the pair (A, B) is not stabilisable).
    """
    p = np.array(q, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):  # divergence is reported below
        for _ in range(max_iterations):
            gain = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
            p_next = q + a.T @ p @ (a - b @ gain)
            if not np.all(np.isfinite(p_next)):
                break
            if np.max(np.abs(p_next - p)) < tolerance * max(1.0, np.max(np.abs(p))):
                return np.linalg.solve(r + b.T @ p_next @ b, b.T @ p_next @ a)
            p = p_next
    raise ValueError(
        f"The Riccati iteration did not converge (in at most {max_iterations} steps); check "
        "that (A, B) is stabilisable and R positive definite, or raise max_iterations."
    )


class CartPoleExpert(Expert):
    """Linear state feedback for ``CartPole-v1``: push right iff ``K . x > 0``.

    The observation is ``x = (cart position, cart velocity, pole angle, pole angular velocity)``.
    All four gains are positive, as in an LQR law for the inverted pendulum on a cart: a pole
    leaning right is caught by pushing right, and a cart drifting right is brought back by first
    pushing right, so that the pole leans left and the cart follows it. With the default gain
    the pole stays up for the whole episode (return 500 in every one of 50 seeded episodes) and
    the cart stays within about 0.2 of the centre.

    Args:
        gain: The feedback gain ``K`` on the four observation components.
    """

    def __init__(self, gain: tuple[float, float, float, float] = (0.5, 1.0, 10.0, 2.0)) -> None:
        super().__init__(gym.spaces.Discrete(2))
        self.gain = np.asarray(gain, dtype=np.float64)

    def _label_batch(self, observations: np.ndarray) -> np.ndarray:
        states = _as_batch(observations, 4, "CartPole")
        return (states @ self.gain > 0.0).astype(np.int64)


class PendulumExpert(Expert):
    """Energy-based swing-up plus LQR balance for ``Pendulum-v1``.

    With ``theta`` measured from upright, the env integrates ``theta'' = a sin(theta) + b u`` with
    ``a = 3g / (2l)`` and ``b = 3 / (m l^2)`` (semi-implicit Euler, ``dt = 0.05``). The energy
    ``E = theta'^2 / 2 + a cos(theta)`` equals ``a`` at rest upright and changes as
    ``dE/dt = b u theta'``, so the swing-up law ``u = k_E (a - E) theta'`` (clipped to the
    torque limit) pumps energy in until the pendulum reaches the top, and brakes when it has too
    much. Near the top the LQR law ``u = -K (theta, theta')`` on the linearised discrete dynamics,
    with the env's own cost (``Q = diag(1, 0.1)``, ``R = 0.001``), balances it. The two laws are
    blended linearly between ``|theta| = blend_angles[1]`` and ``blend_angles[0]``, so the
    control is a continuous function of the observation that a policy network can imitate.

    Mean return about -142 over 100 seeded episodes with random starts (-137 over 50; the best
    RL agents reach about -140 to -150).

    Args:
        energy_gain: The swing-up gain ``k_E``.
        blend_angles: The angles (radians from upright) inside which LQR acts alone, and outside
            which the swing-up law acts alone.
        gravity: The env's ``g`` (``gymnasium.make("Pendulum-v1", g=...)``).
    """

    max_torque = 2.0
    dt = 0.05

    def __init__(
        self,
        energy_gain: float = 0.5,
        blend_angles: tuple[float, float] = (0.5, 1.0),
        gravity: float = 10.0,
    ) -> None:
        super().__init__(gym.spaces.Box(-self.max_torque, self.max_torque, (1,), np.float32))
        if not 0.0 < blend_angles[0] < blend_angles[1] < np.pi:
            raise ValueError(
                f"blend_angles must satisfy 0 < inner < outer < pi, got {blend_angles}; the "
                "default (0.5, 1.0) blends LQR and swing-up between 0.5 and 1 radian."
            )
        self.energy_gain = energy_gain
        self.blend_cosines = (np.cos(blend_angles[0]), np.cos(blend_angles[1]))
        self.gravity_term = 3.0 * gravity / 2.0  # a = 3g / (2l), with m = l = 1
        self.torque_term = 3.0  # b = 3 / (m l^2)
        a, b, dt = self.gravity_term, self.torque_term, self.dt
        # theta_dot' = theta_dot + dt (a theta + b u); theta' = theta + dt theta_dot'
        state_matrix = np.array([[1.0 + a * dt * dt, dt], [a * dt, 1.0]])
        input_matrix = np.array([[b * dt * dt], [b * dt]])
        self.lqr_gain = discrete_lqr_gain(
            state_matrix, input_matrix, np.diag([1.0, 0.1]), np.array([[0.001]])
        )[0]

    def _label_batch(self, observations: np.ndarray) -> np.ndarray:
        cos_theta, sin_theta, theta_dot = _as_batch(observations, 3, "Pendulum").T
        theta = np.arctan2(sin_theta, cos_theta)
        energy = 0.5 * theta_dot**2 + self.gravity_term * cos_theta
        swing_up = self.energy_gain * (self.gravity_term - energy) * theta_dot
        balance = -(self.lqr_gain[0] * theta + self.lqr_gain[1] * theta_dot)
        inner, outer = self.blend_cosines
        weight = np.clip((cos_theta - outer) / (inner - outer), 0.0, 1.0)
        torque = weight * np.clip(balance, -2.0, 2.0) + (1.0 - weight) * swing_up
        return np.clip(torque, -self.max_torque, self.max_torque)[:, None].astype(np.float32)


class MountainCarExpert(Expert):
    """A switching line in the phase plane for ``MountainCar-v0``.

    Push right (action 2) iff ``velocity > slope * (position - pivot)``, else push left (action
    0). Far from the line this is "push in the direction of the velocity", which pumps energy
    into the car; the tilt of the line decides the first push from rest: a car starting left of
    ``pivot`` goes right first, one starting right of it backs up the left slope first. That
    choice saves most of the 10 steps "follow the velocity" loses (-120): mean return about -106
    over 100 seeded episodes (solved is -110), worst episode -118.

    Args:
        slope: The slope of the switching line (velocity per unit of position).
        pivot: The position where the line crosses zero velocity.
    """

    def __init__(self, slope: float = 0.015, pivot: float = -0.46) -> None:
        super().__init__(gym.spaces.Discrete(3))
        self.slope = slope
        self.pivot = pivot

    def _label_batch(self, observations: np.ndarray) -> np.ndarray:
        position, velocity = _as_batch(observations, 2, "MountainCar").T
        push_right = velocity > self.slope * (position - self.pivot)
        return np.where(push_right, 2, 0).astype(np.int64)


class MountainCarContinuousExpert(Expert):
    """Constant throttle in the direction of the velocity for ``MountainCarContinuous-v0``.

    The action is ``+throttle`` when the car moves right, ``-throttle`` when it moves left, and,
    from rest, ``+throttle`` iff the car starts left of ``pivot``. The reward charges
    ``0.1 u^2`` per step, and a lower throttle needs more swings but less fuel in total, so the
    throttle is well below 1: with 0.4 the mean return is about 97 over 100 seeded episodes
    (solved is 90; full throttle gets 92). Below about 0.18 the car never reaches the flag.

    Args:
        throttle: The magnitude of the action, in (0, 1].
        pivot: The start position left of which the first push is to the right.
    """

    def __init__(self, throttle: float = 0.4, pivot: float = -0.45) -> None:
        super().__init__(gym.spaces.Box(-1.0, 1.0, (1,), np.float32))
        if not 0.0 < throttle <= 1.0:
            raise ValueError(
                f"throttle must lie in (0, 1], got {throttle}; about 0.4 gives the best return "
                "and below about 0.18 the car cannot climb the hill."
            )
        self.throttle = throttle
        self.pivot = pivot

    def _label_batch(self, observations: np.ndarray) -> np.ndarray:
        position, velocity = _as_batch(observations, 2, "MountainCarContinuous").T
        from_rest = np.where(position < self.pivot, 1.0, -1.0)
        direction = np.where(velocity > 0.0, 1.0, np.where(velocity < 0.0, -1.0, from_rest))
        return (self.throttle * direction)[:, None].astype(np.float32)


class AcrobotExpert(Expert):
    """Energy pumping on the actuated joint for ``Acrobot-v1``, with an energy ceiling.

    The torque ``tau`` on the second joint changes the total mechanical energy ``E`` of the
    double pendulum at the rate ``dE/dt = tau * theta2'``, so applying ``+1`` or ``-1`` with the
    sign of ``theta2' + velocity_mix * theta1'`` pumps energy in; the small ``theta1'`` term
    (tuned on simulated episodes) times the kicks better against the swing of the first link.
    Pumping without a limit ends, in a few per cent of episodes, in the second link spinning
    fast while the first hangs and the tip never rises; so above ``energy_ceiling`` the torque is
    0 and the swing coasts. (The energy is -19.6 J with both links hanging at rest and +19.6 J
    upright at rest.) Mean return about -79 over 100 seeded episodes (solved is -100), worst
    about -150; pure ``sign(theta2')`` pumping gets about -85 with episodes that never end.

    Args:
        velocity_mix: The weight of the first joint's velocity in the pumping direction.
        energy_ceiling: The energy above which the expert stops pumping.
    """

    def __init__(self, velocity_mix: float = -0.3, energy_ceiling: float = 25.0) -> None:
        super().__init__(gym.spaces.Discrete(3))
        self.velocity_mix = velocity_mix
        self.energy_ceiling = energy_ceiling

    @staticmethod
    def energy(observations: np.ndarray) -> np.ndarray:
        """The mechanical energy of Acrobot-v1's double pendulum (unit masses and lengths).

        Args:
            observations: A batch ``(cos t1, sin t1, cos t2, sin t2, t1', t2')``.

        Returns:
            The kinetic plus potential energy per row (0 at the pivot's height).
        """
        cos1, sin1, cos2, sin2, speed1, speed2 = _as_batch(observations, 6, "Acrobot").T
        cos12 = cos1 * cos2 - sin1 * sin2
        # The inertia matrix of gymnasium's AcrobotEnv._dsdt: lc = 0.5, I = 1, m = l = 1.
        inertia11, inertia12, inertia22 = 3.5 + cos2, 1.25 + 0.5 * cos2, 1.25
        kinetic = 0.5 * (
            inertia11 * speed1**2 + 2.0 * inertia12 * speed1 * speed2 + inertia22 * speed2**2
        )
        potential = 9.8 * (-1.5 * cos1 - 0.5 * cos12)
        return kinetic + potential

    def _label_batch(self, observations: np.ndarray) -> np.ndarray:
        states = _as_batch(observations, 6, "Acrobot")
        pump = np.where(self.velocity_mix * states[:, 4] + states[:, 5] > 0.0, 2, 0)
        return np.where(self.energy(states) < self.energy_ceiling, pump, 1).astype(np.int64)
