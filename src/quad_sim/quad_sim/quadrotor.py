"""
6-DOF quadrotor rigid body with first-order motors and ground contact, fixed-step RK4.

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

The plant's switches (:mod:`quad_sim.plant_params`, all off by default) take a non-ideality
out: ``motor_time_constant = 0`` sets the rotor speeds to their (clipped) command at the start
of every physics step and holds them (no lag); ``ideal_attitude`` sets the attitude to the
setpoint and the body rates to zero at the start of every step and replaces
``T = sum k_f w_i^2`` by the thrust command, with no torque (so ``R(q) [0, 0, T]`` is the
guidance's F_bar: Assumption 1); ``ground_contact = False`` leaves out the ground (free
flight at any height).

Batches: :func:`state_derivative`, :func:`rk4_step` and :func:`physics_step` take one state
``(17,)`` or N of them ``(N, 17)`` (commands ``(N, 4)``, wind ``(N, 3)``); :class:`Quadrotor`
is one plant, :class:`QuadrotorBatch` N plants of one configuration stepped together (the
vectorised Monte Carlo). Row i of a batch is bit for bit the single plant fed row i's inputs:
every sum is written out element-wise (:mod:`quad_common.vectors`), in the same order for both.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from quad_common.rotations import (
    body_z_axis_parts, quat_normalize, quat_product_parts, yaw_quaternion)
from quad_common.vectors import split_last, stack_last
from quad_sim.plant_params import PlantConfig
from quad_sim.rotor_allocation import RotorAllocation, wrench_parts

POSITION = slice(0, 3)
VELOCITY = slice(3, 6)
QUATERNION = slice(6, 10)
BODY_RATES = slice(10, 13)
ROTOR_SPEEDS = slice(13, 17)
STATE_SIZE = 17
_Z, _VZ = 2, 5


@dataclass(frozen=True, eq=False)
class DynamicsConstants:
    """Constants of :func:`physics_step`, precomputed once from a :class:`PlantConfig`."""

    mass: float                                 # kg
    gravity: float                              # m/s^2
    inertia: tuple[float, float, float]         # kg m^2, diagonal of J
    inverse_inertia: tuple[float, float, float]  # 1/(kg m^2), diagonal of J^-1
    inverse_motor_time_constant: float          # 1/s, 0 when there is no motor lag
    allocation_matrix: np.ndarray               # squared rotor speeds -> [T (N), tau (N m)]
    instant_motors: bool = False                # no motor lag: rotor speed = command
    ground_contact: bool = True                 # the ground at z = 0 holds the vehicle
    allocation_rows: tuple = field(init=False)  # the same matrix as rows of floats

    def __post_init__(self) -> None:
        rows = tuple(tuple(row) for row in np.asarray(self.allocation_matrix).tolist())
        object.__setattr__(self, 'allocation_rows', rows)

    @classmethod
    def from_config(cls, config: PlantConfig) -> DynamicsConstants:
        """Precompute ``J``, ``J^-1``, ``1/tau`` (0: no lag) and the allocation matrix."""
        tau = config.motor_time_constant
        instant = tau == 0.0
        return cls(mass=config.mass, gravity=config.gravity, inertia=config.inertia,
                   inverse_inertia=tuple(1.0 / j for j in config.inertia),
                   inverse_motor_time_constant=0.0 if instant else 1.0 / tau,
                   allocation_matrix=RotorAllocation(config).matrix, instant_motors=instant,
                   ground_contact=config.ground_contact)


def state_derivative(state: np.ndarray, rotor_speed_command: np.ndarray,
                     wind_force: np.ndarray, constants: DynamicsConstants,
                     thrust_command: np.ndarray | float | None = None) -> np.ndarray:
    """
    Time derivative of ``state`` (17) in free flight: eqs. 1-2, Euler, kinematics, motors.

    ``rotor_speed_command`` in rad/s (4), ``wind_force`` ``F_G^d`` in N (3, world). A batch:
    ``state`` (N, 17), commands (N, 4), wind (N, 3) give (N, 17). ``thrust_command`` (N, or
    (N,)): the ideal attitude response's thrust, replacing the rotors' with no torque.
    """
    (_, _, _, vx, vy, vz, qx, qy, qz, qw, wx, wy, wz, r1, r2, r3, r4) = split_last(state)
    c1, c2, c3, c4 = split_last(rotor_speed_command)
    fx, fy, fz = split_last(wind_force)
    if thrust_command is None:
        thrust, tau_x, tau_y, tau_z = wrench_parts(constants.allocation_rows,
                                                   (r1 * r1, r2 * r2, r3 * r3, r4 * r4))
    else:
        thrust, tau_x, tau_y, tau_z = thrust_command, 0.0, 0.0, 0.0
    q = (qx, qy, qz, qw)
    bz_x, bz_y, bz_z = body_z_axis_parts(qx, qy, qz, qw)
    q_dot = quat_product_parts(q, (0.5 * wx, 0.5 * wy, 0.5 * wz, 0.0))
    m, g = constants.mass, constants.gravity
    jx, jy, jz = constants.inertia
    ix, iy, iz = constants.inverse_inertia
    inv_tau = constants.inverse_motor_time_constant
    return stack_last((
        vx, vy, vz,
        # eqs. 1-2: R(q) [0, 0, T] is T times R's third column (body z in the world frame)
        (thrust * bz_x + fx) / m,
        (thrust * bz_y + fy) / m,
        (thrust * bz_z + fz) / m - g,
        *q_dot,
        # Euler, diagonal J: w x (J w) = ((jz - jy) wy wz, (jx - jz) wz wx, (jy - jx) wx wy)
        (tau_x - (jz - jy) * wy * wz) * ix,
        (tau_y - (jx - jz) * wz * wx) * iy,
        (tau_z - (jy - jx) * wx * wy) * iz,
        # motors (Table 1 time constant)
        (c1 - r1) * inv_tau, (c2 - r2) * inv_tau, (c3 - r3) * inv_tau, (c4 - r4) * inv_tau,
    ))


def rk4_step(state: np.ndarray, rotor_speed_command: np.ndarray, wind_force: np.ndarray,
             constants: DynamicsConstants, step: float,
             thrust_command: np.ndarray | float | None = None) -> np.ndarray:
    """
    One classic 4th-order Runge-Kutta step of ``step`` seconds; ``q`` renormalised after.

    One state (17) or a batch (N, 17), as :func:`state_derivative`.
    """
    u, f, c, t = rotor_speed_command, wind_force, constants, thrust_command
    k1 = state_derivative(state, u, f, c, t)
    k2 = state_derivative(state + (0.5 * step) * k1, u, f, c, t)
    k3 = state_derivative(state + (0.5 * step) * k2, u, f, c, t)
    k4 = state_derivative(state + step * k3, u, f, c, t)
    increment = k2 + k3            # state + (step / 6) (k1 + 2 (k2 + k3) + k4), in place
    increment *= 2.0
    increment += k1
    increment += k4
    increment *= step / 6.0
    result = state + increment
    result[..., QUATERNION] = quat_normalize(result[..., QUATERNION])
    return result


def lifts_off(state: np.ndarray, wind_force: np.ndarray, constants: DynamicsConstants,
              thrust_command: np.ndarray | float | None = None) -> np.ndarray:
    """
    Whether the net vertical force ``T R_zz + F_z^d - m g`` (N) is upward (per state).

    ``T`` is the rotors' thrust, or ``thrust_command`` (N) with the ideal attitude response.
    """
    (_, _, _, _, _, _, x, y, z, w, _, _, _, r1, r2, r3, r4) = split_last(state)
    thrust = (wrench_parts(constants.allocation_rows[:1], (r1 * r1, r2 * r2, r3 * r3, r4 * r4))[0]
              if thrust_command is None else thrust_command)
    vertical_thrust = thrust * body_z_axis_parts(x, y, z, w)[2]
    return np.asarray(vertical_thrust + split_last(wind_force)[2]
                      - constants.mass * constants.gravity > 0.0)


def physics_step(state: np.ndarray, rotor_speed_command: np.ndarray, wind_force: np.ndarray,
                 constants: DynamicsConstants, step: float,
                 ideal_setpoint: tuple[np.ndarray | float, np.ndarray] | None = None
                 ) -> np.ndarray:
    """
    One physics step with the ground at z = 0 (module docstring); one state or a batch.

    A state resting on the ground (z == 0) that the net vertical force does not lift keeps
    its pose with no velocity and no body rates, only its motors evolve; a state that the
    step takes below the ground is put back on it with no downward velocity.
    ``ideal_setpoint`` = (thrust N (or (N,)), attitude [x, y, z, w] (4 or (N, 4))): the ideal
    attitude response (module docstring); None: the rotors act.
    """
    thrust = None
    if constants.instant_motors or ideal_setpoint is not None:
        state = state.copy(order='K')
        if constants.instant_motors:
            state[..., ROTOR_SPEEDS] = rotor_speed_command
        if ideal_setpoint is not None:
            thrust, state[..., QUATERNION] = ideal_setpoint
            state[..., BODY_RATES] = 0.0
    free = rk4_step(state, rotor_speed_command, wind_force, constants, step, thrust)
    if not constants.ground_contact:
        return free
    resting = state[..., _Z] == 0.0
    if resting.any():
        held = resting & ~lifts_off(state, wind_force, constants, thrust)
        if held.any():
            kept = state.copy()
            kept[..., VELOCITY] = 0.0
            kept[..., BODY_RATES] = 0.0
            kept[..., ROTOR_SPEEDS] = free[..., ROTOR_SPEEDS]
            free = np.where(held[..., None], kept, free)
    below = free[..., _Z] <= 0.0   # on or below the ground: no downward speed
    if below.any():
        free[..., _VZ] = np.where(below, np.maximum(free[..., _VZ], 0.0), free[..., _VZ])
        free[..., _Z] = np.where(below, 0.0, free[..., _Z])
    return free


def initial_state(config: PlantConfig) -> np.ndarray:
    """At rest at ``initial_position``, level, heading ``initial_yaw``, motors off."""
    state = np.zeros(STATE_SIZE)
    state[POSITION] = config.initial_position
    state[QUATERNION] = yaw_quaternion(config.initial_yaw)
    return state


class VehicleState:
    """Views of one vehicle's state ``self._state`` (17, the slices above), each a copy."""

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


class Quadrotor(VehicleState):
    """The plant: integrates the state at the physics step under held commands and wind."""

    def __init__(self, config: PlantConfig) -> None:
        self._constants = DynamicsConstants.from_config(config)
        self._step_ns = config.physics_step_ns
        self._step_s = config.physics_step_ns * 1e-9
        self._max_rotor_speed = config.max_rotor_speed
        self._ideal_attitude = config.ideal_attitude
        self._state = initial_state(config)

    def advance(self, rotor_speed_command: np.ndarray, wind_force: np.ndarray,
                duration_ns: int, thrust_command: float | None = None,
                attitude_setpoint: np.ndarray | None = None) -> None:
        """
        Integrate ``duration_ns`` (a whole number of physics steps) with the inputs held.

        ``rotor_speed_command`` (rad/s, 4) is clipped to the motors' ``[0, w_max]``;
        ``wind_force`` is ``F_G^d`` (N, 3, world). ``thrust_command`` (N) and
        ``attitude_setpoint`` ([x, y, z, w]) are what an ``ideal_attitude`` plant follows
        (required there, not used otherwise). Raises ``ValueError`` on bad inputs.
        """
        command = _finite_vector(rotor_speed_command, 4, 'rotor_speed_command')
        command = np.clip(command, 0.0, self._max_rotor_speed)
        wind = _finite_vector(wind_force, 3, 'wind_force')
        _check_duration(duration_ns, self._step_ns)
        setpoint = None
        if self._ideal_attitude:
            setpoint = checked_ideal_setpoint(thrust_command, attitude_setpoint, None)
        for _ in range(int(duration_ns) // self._step_ns):
            self._state = physics_step(self._state, command, wind, self._constants,
                                       self._step_s, setpoint)

    @property
    def on_ground(self) -> bool:
        """Whether the vehicle touches the ground (z == 0)."""
        return bool(self._state[_Z] == 0.0)


class QuadrotorBatch:
    """
    N plants of one :class:`PlantConfig`, integrated together: state (N, 17), column-major.

    The same steps as :class:`Quadrotor` (:func:`physics_step`); each row is one mission.
    """

    def __init__(self, config: PlantConfig, n: int) -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f'n: expected a positive number of plants, got {n!r}')
        self._constants = DynamicsConstants.from_config(config)
        self._step_ns = config.physics_step_ns
        self._step_s = config.physics_step_ns * 1e-9
        self._max_rotor_speed = config.max_rotor_speed
        self._ideal_attitude = config.ideal_attitude
        self._state = np.asfortranarray(np.tile(initial_state(config), (int(n), 1)))

    @property
    def size(self) -> int:
        """N, the number of plants."""
        return self._state.shape[0]

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the plants ``rows`` (indices, in their order): the batch shrinks to them."""
        rows = np.asarray(rows, dtype=np.intp)
        if rows.size == 0:
            raise ValueError('keep: expected at least one plant to keep')
        self._state = np.asfortranarray(self._state[rows])

    def advance(self, rotor_speed_commands: np.ndarray, wind_forces: np.ndarray,
                duration_ns: int, thrust_commands: np.ndarray | None = None,
                attitude_setpoints: np.ndarray | None = None) -> None:
        """
        Integrate each plant ``duration_ns`` with its inputs held, as :meth:`Quadrotor.advance`.

        ``rotor_speed_commands`` (rad/s, (N, 4)) are clipped to ``[0, w_max]``;
        ``wind_forces`` are ``F_G^d`` (N, (N, 3), world); ``thrust_commands`` (N, (N,)) and
        ``attitude_setpoints`` ((N, 4)) as in :meth:`Quadrotor.advance`. Raises
        ``ValueError`` on bad inputs.
        """
        n = self.size
        command = _finite_vector(rotor_speed_commands, 4, 'rotor_speed_commands', n)
        command = np.asfortranarray(np.clip(command, 0.0, self._max_rotor_speed))
        wind = np.asfortranarray(_finite_vector(wind_forces, 3, 'wind_forces', n))
        _check_duration(duration_ns, self._step_ns)
        setpoint = None
        if self._ideal_attitude:
            setpoint = checked_ideal_setpoint(thrust_commands, attitude_setpoints, n)
        state, constants, step_s = self._state, self._constants, self._step_s
        for _ in range(int(duration_ns) // self._step_ns):
            state = physics_step(state, command, wind, constants, step_s, setpoint)
        self._state = state

    @property
    def state(self) -> np.ndarray:
        """Return the states (N, 17), a copy (column slices as in the module docstring)."""
        return np.array(self._state)

    @property
    def positions(self) -> np.ndarray:
        """``r_G`` (m, world ENU), (N, 3), a copy."""
        return np.array(self._state[:, POSITION])

    @property
    def velocities(self) -> np.ndarray:
        """Velocities (m/s, world), (N, 3), a copy."""
        return np.array(self._state[:, VELOCITY])

    @property
    def quaternions(self) -> np.ndarray:
        """Attitudes ``[x, y, z, w]``, body to world, (N, 4), a copy."""
        return np.array(self._state[:, QUATERNION])

    @property
    def body_rates(self) -> np.ndarray:
        """Angular velocities (rad/s, body frame), (N, 3), a copy."""
        return np.array(self._state[:, BODY_RATES])

    @property
    def rotor_speeds(self) -> np.ndarray:
        """Rotor speeds (rad/s), (N, 4), a copy."""
        return np.array(self._state[:, ROTOR_SPEEDS])


def _check_duration(duration_ns: int, step_ns: int) -> None:
    if (isinstance(duration_ns, bool) or not isinstance(duration_ns, (int, np.integer))
            or duration_ns < 0 or duration_ns % step_ns):
        raise ValueError(f'duration_ns: expected a non-negative whole multiple of the '
                         f'physics step ({step_ns} ns), got {duration_ns!r}')


def checked_ideal_setpoint(thrust: np.ndarray | float | None, attitude: np.ndarray | None,
                           batch: int | None) -> tuple[np.ndarray | float, np.ndarray]:
    """Return the (thrust N, attitude [x, y, z, w]) an ideal_attitude plant follows, checked."""
    if thrust is None or attitude is None:
        raise ValueError('thrust_command, attitude_setpoint: required by an ideal_attitude '
                         'plant (the body follows the setpoint), got None')
    value = np.asarray(thrust, dtype=float)
    if value.shape != (() if batch is None else (batch,)) or not np.isfinite(value).all():
        what = 'a finite number' if batch is None else f'{batch} finite numbers'
        raise ValueError(f'thrust_command: expected {what} (N), got {thrust!r}')
    return (float(value) if batch is None else value,
            _finite_vector(attitude, 4, 'attitude_setpoint', batch))


def _finite_vector(value: np.ndarray, size: int, name: str, batch: int | None = None
                   ) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    shape = (size,) if batch is None else (batch, size)
    if array.shape != shape or not np.isfinite(array).all():
        what = f'{size} finite numbers' if batch is None else f'finite numbers of shape {shape}'
        raise ValueError(f'{name}: expected {what}, got {value!r}')
    return array
