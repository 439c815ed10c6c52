"""6-DOF quadrotor rigid body with first-order motors and ground contact, fixed-step RK4.

State vector (17 floats), indexed by the slices below:

- ``r_G`` position (m, world ENU, z up) and ``r_G_dot`` velocity (m/s, world);
- ``q`` attitude quaternion ``[x, y, z, w]``, body to world (``R(q) = D^T`` of eq. 2);
- ``w`` body rates (rad/s, body frame);
- rotor speeds ``w_1..w_4`` (rad/s), numbered as in :mod:`quad_sim.rotor_allocation`.

Dynamics:

- eqs. 1-2: ``r_G_ddot = (R(q) [0, 0, T] + F_G^d) / m + [0, 0, -g]``, ``T = sum k_f w_i^2``;
- Euler: ``J w_dot = tau - w x (J w)`` with diagonal ``J`` (Table 1);
- kinematics: ``q_dot = 0.5 q * [w, 0]`` (Hamilton product, ``w`` in the body frame);
- motors (Table 1 time constant): ``w_i_dot = (w_cmd_i - w_i) / tau``.

Ground at z = 0: after each step a vehicle below it is put back on it with no downward
velocity (it neither sinks nor bounces); while it rests there (z == 0) and the net vertical
force ``T R_zz + F_z^d - m g`` does not lift it, the ground holds it still (static friction,
no sliding, no tipping) and only the motors evolve. Free flight is plain RK4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quad_common.rotations import quat_multiply, quat_normalize, quat_to_matrix, yaw_quaternion
from quad_sim.plant_params import PlantConfig
from quad_sim.rotor_allocation import RotorAllocation

POSITION = slice(0, 3)
VELOCITY = slice(3, 6)
QUATERNION = slice(6, 10)
BODY_RATES = slice(10, 13)
ROTOR_SPEEDS = slice(13, 17)
STATE_SIZE = 17
_Z, _VZ = 2, 5


@dataclass(frozen=True, eq=False)
class DynamicsConstants:
    """Constants of :func:`state_derivative`, precomputed once from a :class:`PlantConfig`."""

    mass: float                                 # kg
    gravity: float                              # m/s^2
    inertia: tuple[float, float, float]         # kg m^2, diagonal of J
    inverse_inertia: tuple[float, float, float]  # 1/(kg m^2), diagonal of J^-1
    inverse_motor_time_constant: float          # 1/s
    allocation_matrix: np.ndarray               # squared rotor speeds -> [T (N), tau (N m)]

    @classmethod
    def from_config(cls, config: PlantConfig) -> DynamicsConstants:
        """Precompute ``J``, ``J^-1``, ``1/tau`` and the allocation matrix."""
        return cls(mass=config.mass, gravity=config.gravity, inertia=config.inertia,
                   inverse_inertia=tuple(1.0 / j for j in config.inertia),
                   inverse_motor_time_constant=1.0 / config.motor_time_constant,
                   allocation_matrix=RotorAllocation(config).matrix)


def state_derivative(state: np.ndarray, rotor_speed_command: np.ndarray,
                     wind_force: np.ndarray, constants: DynamicsConstants) -> np.ndarray:
    """Time derivative of ``state`` (17) in free flight: eqs. 1-2, Euler, kinematics, motors.

    ``rotor_speed_command`` in rad/s (4), ``wind_force`` ``F_G^d`` in N (3, world).
    """
    rotors = state[ROTOR_SPEEDS]
    thrust, tau_x, tau_y, tau_z = (constants.allocation_matrix @ (rotors * rotors)).tolist()
    vx, vy, vz, qx, qy, qz, qw, wx, wy, wz = state[VELOCITY.start:BODY_RATES.stop].tolist()
    q = (qx, qy, qz, qw)
    _, _, body_z = quat_to_matrix(q).T.tolist()
    q_dot = quat_multiply(q, (0.5 * wx, 0.5 * wy, 0.5 * wz, 0.0)).tolist()
    fx, fy, fz = np.asarray(wind_force, dtype=float).tolist()
    m, g = constants.mass, constants.gravity
    jx, jy, jz = constants.inertia
    ix, iy, iz = constants.inverse_inertia
    rigid_body = np.array([
        vx, vy, vz,
        # eqs. 1-2: R(q) [0, 0, T] is T times R's third column (body z in the world frame)
        (thrust * body_z[0] + fx) / m,
        (thrust * body_z[1] + fy) / m,
        (thrust * body_z[2] + fz) / m - g,
        *q_dot,
        # Euler, diagonal J: w x (J w) = ((jz - jy) wy wz, (jx - jz) wz wx, (jy - jx) wx wy)
        (tau_x - (jz - jy) * wy * wz) * ix,
        (tau_y - (jx - jz) * wz * wx) * iy,
        (tau_z - (jy - jx) * wx * wy) * iz,
    ])
    motors = (rotor_speed_command - rotors) * constants.inverse_motor_time_constant
    return np.concatenate((rigid_body, motors))


def rk4_step(state: np.ndarray, rotor_speed_command: np.ndarray, wind_force: np.ndarray,
             constants: DynamicsConstants, step: float) -> np.ndarray:
    """One classic 4th-order Runge-Kutta step of ``step`` seconds; ``q`` renormalised after."""
    k1 = state_derivative(state, rotor_speed_command, wind_force, constants)
    k2 = state_derivative(state + (0.5 * step) * k1, rotor_speed_command, wind_force, constants)
    k3 = state_derivative(state + (0.5 * step) * k2, rotor_speed_command, wind_force, constants)
    k4 = state_derivative(state + step * k3, rotor_speed_command, wind_force, constants)
    result = state + (step / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    result[QUATERNION] = quat_normalize(result[QUATERNION])
    return result


def initial_state(config: PlantConfig) -> np.ndarray:
    """At rest at ``initial_position``, level, heading ``initial_yaw``, motors off."""
    state = np.zeros(STATE_SIZE)
    state[POSITION] = config.initial_position
    state[QUATERNION] = yaw_quaternion(config.initial_yaw)
    return state


class Quadrotor:
    """The plant: integrates the state at the physics step under held commands and wind."""

    def __init__(self, config: PlantConfig) -> None:
        self._constants = DynamicsConstants.from_config(config)
        self._step_ns = config.physics_step_ns
        self._step_s = config.physics_step_ns * 1e-9
        self._max_rotor_speed = config.max_rotor_speed
        self._state = initial_state(config)

    def advance(self, rotor_speed_command: np.ndarray, wind_force: np.ndarray,
                duration_ns: int) -> None:
        """Integrate ``duration_ns`` (a whole number of physics steps) with both inputs held.

        ``rotor_speed_command`` (rad/s, 4) is clipped to the motors' ``[0, w_max]``;
        ``wind_force`` is ``F_G^d`` (N, 3, world). Raises ``ValueError`` on bad inputs.
        """
        command = _finite_vector(rotor_speed_command, 4, 'rotor_speed_command')
        command = np.clip(command, 0.0, self._max_rotor_speed)
        wind = _finite_vector(wind_force, 3, 'wind_force')
        if (isinstance(duration_ns, bool) or not isinstance(duration_ns, (int, np.integer))
                or duration_ns < 0 or duration_ns % self._step_ns):
            raise ValueError(f'duration_ns: expected a non-negative whole multiple of the '
                             f'physics step ({self._step_ns} ns), got {duration_ns!r}')
        for _ in range(int(duration_ns) // self._step_ns):
            self._state = self._step(self._state, command, wind)

    def _step(self, state: np.ndarray, command: np.ndarray, wind: np.ndarray) -> np.ndarray:
        free = rk4_step(state, command, wind, self._constants, self._step_s)
        if state[_Z] == 0.0 and not self._lifts_off(state, wind):
            held = state.copy()
            held[VELOCITY] = 0.0
            held[BODY_RATES] = 0.0
            held[ROTOR_SPEEDS] = free[ROTOR_SPEEDS]
            return held
        if free[_Z] < 0.0:
            free[_Z] = 0.0
            free[_VZ] = max(free[_VZ], 0.0)
        return free

    def _lifts_off(self, state: np.ndarray, wind: np.ndarray) -> bool:
        """Whether the net vertical force ``T R_zz + F_z^d - m g`` (N) is upward."""
        rotors = state[ROTOR_SPEEDS]
        thrust = float(self._constants.allocation_matrix[0] @ (rotors * rotors))
        vertical_thrust = thrust * quat_to_matrix(state[QUATERNION])[2, 2]
        return vertical_thrust + wind[2] - self._constants.mass * self._constants.gravity > 0.0

    @property
    def position(self) -> np.ndarray:
        """``r_G`` (m, world ENU), a copy."""
        return self._state[POSITION].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Velocity (m/s, world), a copy."""
        return self._state[VELOCITY].copy()

    @property
    def quaternion(self) -> np.ndarray:
        """Attitude ``[x, y, z, w]``, body to world, a copy."""
        return self._state[QUATERNION].copy()

    @property
    def body_rates(self) -> np.ndarray:
        """Angular velocity (rad/s, body frame), a copy."""
        return self._state[BODY_RATES].copy()

    @property
    def rotor_speeds(self) -> np.ndarray:
        """Rotor speeds (rad/s, 4), a copy."""
        return self._state[ROTOR_SPEEDS].copy()

    @property
    def on_ground(self) -> bool:
        """Whether the vehicle touches the ground (z == 0)."""
        return bool(self._state[_Z] == 0.0)


def _finite_vector(value: np.ndarray, size: int, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (size,) or not np.isfinite(array).all():
        raise ValueError(f'{name}: expected {size} finite numbers, got {value!r}')
    return array
