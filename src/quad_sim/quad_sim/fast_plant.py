"""
The single-vehicle plant of the node graph and the offline runner, compiled: one call a step.

The same physics as :mod:`quad_sim.quadrotor` (rigid body, eqs. 1-2, Euler, quaternion
kinematics, first-order motors, ground contact at z = 0, classic RK4 at the physics step),
written on scalars in the order of operations of :func:`quad_sim.quadrotor.physics_step`
and compiled by numba (no numpy call per step: a physics step costs about 1 us instead of
41 us). :class:`FastQuadrotor` also takes the wrench itself: the rotor allocation of
:class:`quad_sim.rotor_allocation.RotorAllocation` (the inverse map, squares clipped to
``[0, w_max^2]``, then the square root) and the clip of the commands to ``[0, w_max]`` run
inside the same call. The batched numpy plant (:class:`quad_sim.quadrotor.QuadrotorBatch`)
stays the Monte Carlo path; a batch row and this plant agree to 1e-9 m (tested).

The plant's switches of :mod:`quad_sim.quadrotor` are the same branches here: no motor lag
(``1/tau = 0`` and the rotor speeds set to the command at each step's start), the ideal
attitude response (attitude set to the setpoint and body rates to zero at each step's start,
the thrust command in place of the rotors', no torque) and no ground contact.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np
from quad_sim.plant_params import PlantConfig
from quad_sim.quadrotor import (checked_ideal_setpoint, initial_state, QUATERNION, VehicleState,
                                VELOCITY)
from quad_sim.rotor_allocation import RotorAllocation

# indices into the constants vector of _advance
(_MASS, _GRAVITY, _JX, _JY, _JZ, _IX, _IY, _IZ, _INV_TAU, _W_MAX, _W_MAX_SQUARED,
 _INSTANT, _GROUND) = range(13)   # _INSTANT, _GROUND: 1.0 or 0.0 (no motor lag; ground on)
_ALLOCATION = 13   # 16 entries: M row-major, squared rotor speeds -> [T, tau]
_INVERSE = 29      # 16 entries: M^-1 row-major
_CONSTANTS = 45
_NO_SETPOINT = np.empty(0)   # _advance's ideal_q when the rotors act


@njit(cache=True)
def _row_sum(c, row, s1, s2, s3, s4):
    """``M w^2`` of one row, the zero coefficients left out (:func:`wrench_parts`)."""
    squares = (s1, s2, s3, s4)
    total = 0.0
    first = True
    for j in range(4):
        coefficient = c[_ALLOCATION + 4 * row + j]
        if coefficient != 0.0:
            term = coefficient * squares[j]
            total = term if first else total + term
            first = False
    return total


@njit(cache=True)
def _derivative(s, cmd, wind, c, ideal, ideal_thrust, out):
    """
    :func:`quad_sim.quadrotor.state_derivative` of ``s`` (17) into ``out`` (17); ``ideal``.

    ``ideal_thrust`` (N) and no torque replace the rotors' wrench (the ideal attitude response).
    """
    vx, vy, vz = s[3], s[4], s[5]
    qx, qy, qz, qw = s[6], s[7], s[8], s[9]
    wx, wy, wz = s[10], s[11], s[12]
    r1, r2, r3, r4 = s[13], s[14], s[15], s[16]
    s1, s2, s3, s4 = r1 * r1, r2 * r2, r3 * r3, r4 * r4
    if not ideal:
        thrust = _row_sum(c, 0, s1, s2, s3, s4)
        tau_x = _row_sum(c, 1, s1, s2, s3, s4)
        tau_y = _row_sum(c, 2, s1, s2, s3, s4)
        tau_z = _row_sum(c, 3, s1, s2, s3, s4)
    else:
        thrust, tau_x, tau_y, tau_z = ideal_thrust, 0.0, 0.0, 0.0
    bz_x = 2.0 * (qx * qz + qy * qw)
    bz_y = 2.0 * (qy * qz - qx * qw)
    bz_z = 1.0 - 2.0 * (qx * qx + qy * qy)
    hx, hy, hz = 0.5 * wx, 0.5 * wy, 0.5 * wz   # q_dot = q * [w / 2, 0]
    m, g = c[_MASS], c[_GRAVITY]
    jx, jy, jz = c[_JX], c[_JY], c[_JZ]
    inv_tau = c[_INV_TAU]
    out[0], out[1], out[2] = vx, vy, vz
    out[3] = (thrust * bz_x + wind[0]) / m
    out[4] = (thrust * bz_y + wind[1]) / m
    out[5] = (thrust * bz_z + wind[2]) / m - g
    out[6] = qw * hx + qy * hz - qz * hy
    out[7] = qw * hy - qx * hz + qz * hx
    out[8] = qw * hz + qx * hy - qy * hx
    out[9] = -(qx * hx) - qy * hy - qz * hz
    out[10] = (tau_x - (jz - jy) * wy * wz) * c[_IX]
    out[11] = (tau_y - (jx - jz) * wz * wx) * c[_IY]
    out[12] = (tau_z - (jy - jx) * wx * wy) * c[_IZ]
    out[13] = (cmd[0] - r1) * inv_tau
    out[14] = (cmd[1] - r2) * inv_tau
    out[15] = (cmd[2] - r3) * inv_tau
    out[16] = (cmd[3] - r4) * inv_tau


@njit(cache=True)
def _rotor_command(thrust, torque, c, cmd):
    """Rotor speed commands (rad/s) of a wrench: :meth:`RotorAllocation.rotor_speeds`, clipped."""
    wrench = (thrust, torque[0], torque[1], torque[2])
    for i in range(4):
        total = c[_INVERSE + 4 * i] * wrench[0]
        for j in range(1, 4):
            total = total + c[_INVERSE + 4 * i + j] * wrench[j]
        squared = min(max(total, 0.0), c[_W_MAX_SQUARED])
        cmd[i] = min(max(math.sqrt(squared), 0.0), c[_W_MAX])


@njit(cache=True)
def _advance(state, thrust, torque, wind, c, step, steps, ideal_q):
    """
    Advance ``state`` in place by ``steps`` physics steps of ``step`` s under the held wrench.

    ``ideal_q`` (4, [x, y, z, w]) is the ideal attitude response's setpoint, or empty.
    """
    cmd = np.empty(4)
    _rotor_command(thrust, torque, c, cmd)
    ideal = ideal_q.size == 4
    k1, k2, k3, k4 = np.empty(17), np.empty(17), np.empty(17), np.empty(17)
    stage = np.empty(17)
    free = np.empty(17)
    half = 0.5 * step
    sixth = step / 6.0
    for _ in range(steps):
        if c[_INSTANT] != 0.0:
            for i in range(4):
                state[13 + i] = cmd[i]
        if ideal:
            for i in range(4):
                state[6 + i] = ideal_q[i]
            for i in range(10, 13):
                state[i] = 0.0
        _derivative(state, cmd, wind, c, ideal, thrust, k1)
        for i in range(17):
            stage[i] = state[i] + half * k1[i]
        _derivative(stage, cmd, wind, c, ideal, thrust, k2)
        for i in range(17):
            stage[i] = state[i] + half * k2[i]
        _derivative(stage, cmd, wind, c, ideal, thrust, k3)
        for i in range(17):
            stage[i] = state[i] + step * k3[i]
        _derivative(stage, cmd, wind, c, ideal, thrust, k4)
        for i in range(17):
            free[i] = state[i] + ((((k2[i] + k3[i]) * 2.0) + k1[i]) + k4[i]) * sixth
        x, y, z, w = free[6], free[7], free[8], free[9]
        norm = math.sqrt(((x * x + y * y) + z * z) + w * w)
        for i in range(6, 10):
            free[i] = free[i] / norm
        if c[_GROUND] == 0.0:
            for i in range(17):
                state[i] = free[i]
            continue
        if state[2] == 0.0:   # resting on the ground: held unless the net force lifts it
            s1, s2 = state[13] * state[13], state[14] * state[14]
            s3, s4 = state[15] * state[15], state[16] * state[16]
            qx, qy = state[6], state[7]
            lift = thrust if ideal else _row_sum(c, 0, s1, s2, s3, s4)
            vertical = lift * (1.0 - 2.0 * (qx * qx + qy * qy))
            if not vertical + wind[2] - c[_MASS] * c[_GRAVITY] > 0.0:
                for i in range(13):
                    free[i] = state[i]
                for i in range(3, 6):
                    free[i] = 0.0
                for i in range(10, 13):
                    free[i] = 0.0
        if free[2] <= 0.0:   # on or below the ground: no downward speed
            free[5] = max(free[5], 0.0)
            free[2] = 0.0
        for i in range(17):
            state[i] = free[i]


def plant_constants(config: PlantConfig) -> np.ndarray:
    """
    Return the constants vector of the compiled step.

    Its entries: m, g, J, J^-1, 1/tau, w_max, w_max^2, M, M^-1.
    """
    allocation = RotorAllocation(config)
    c = np.empty(_CONSTANTS)
    c[_MASS], c[_GRAVITY] = config.mass, config.gravity
    c[_JX:_JZ + 1] = config.inertia
    c[_IX:_IZ + 1] = [1.0 / j for j in config.inertia]
    instant = config.motor_time_constant == 0.0
    c[_INV_TAU] = 0.0 if instant else 1.0 / config.motor_time_constant
    c[_INSTANT], c[_GROUND] = float(instant), float(config.ground_contact)
    c[_W_MAX] = config.max_rotor_speed
    c[_W_MAX_SQUARED] = config.max_rotor_speed ** 2   # as RotorAllocation computes it
    c[_ALLOCATION:_INVERSE] = allocation.matrix.ravel()
    c[_INVERSE:_CONSTANTS] = np.linalg.inv(allocation.matrix).ravel()
    return c


class FastQuadrotor(VehicleState):
    """One plant, advanced under a wrench: the attitude loop's output, allocated inside."""

    def __init__(self, config: PlantConfig) -> None:
        self._constants = plant_constants(config)
        self._step_ns = config.physics_step_ns
        self._step_s = config.physics_step_ns * 1e-9
        self._ideal_attitude = config.ideal_attitude
        self._state = initial_state(config)
        # The compiled step's first call loads it from numba's cache (0.29 s on the
        # development VM; it compiles when there is no cache): paid here, at construction,
        # not inside the first step of a run. Zero steps on a copy: the state is untouched.
        _advance(self._state.copy(), 0.0, np.zeros(3), np.zeros(3), self._constants,
                 self._step_s, 0, _NO_SETPOINT)

    def advance(self, thrust: float, torque: np.ndarray, wind_force: np.ndarray,
                duration_ns: int, attitude_setpoint: np.ndarray | None = None) -> None:
        """
        Integrate ``duration_ns`` (a whole number of physics steps) under a held wrench.

        ``thrust`` (N, body z) and ``torque`` (N m, 3, body) become rotor speed commands as
        :meth:`RotorAllocation.rotor_speeds` gives them (then clipped to ``[0, w_max]``);
        ``wind_force`` is ``F_G^d`` (N, 3, world). ``attitude_setpoint`` ([x, y, z, w]) is
        what an ``ideal_attitude`` plant follows, with ``thrust`` as its thrust (required
        there, not used otherwise). Raises ``ValueError`` on bad inputs.
        """
        torque = np.asarray(torque, dtype=float)
        wind = np.asarray(wind_force, dtype=float)
        if (torque.shape != (3,) or wind.shape != (3,) or not math.isfinite(thrust)
                or not (np.isfinite(torque).all() and np.isfinite(wind).all())):
            raise ValueError(f'expected a finite thrust, torque (3) and wind_force (3), got '
                             f'{thrust!r}, {torque!r} and {wind_force!r}')
        if (isinstance(duration_ns, bool) or not isinstance(duration_ns, (int, np.integer))
                or duration_ns < 0 or duration_ns % self._step_ns):
            raise ValueError(f'duration_ns: expected a non-negative whole multiple of the '
                             f'physics step ({self._step_ns} ns), got {duration_ns!r}')
        setpoint = _NO_SETPOINT
        if self._ideal_attitude:
            _, setpoint = checked_ideal_setpoint(thrust, attitude_setpoint, None)
            setpoint = np.asarray(setpoint, dtype=float)
        _advance(self._state, float(thrust), torque, wind, self._constants, self._step_s,
                 int(duration_ns) // self._step_ns, setpoint)

    @property
    def state(self) -> np.ndarray:
        """Return a copy of the 17 state values (slices of :mod:`quad_sim.quadrotor`)."""
        return self._state.copy()

    @property
    def body_velocity(self) -> tuple[float, float, float]:
        """
        Velocity in the body frame (m/s), R(q)^T r_G dot.

        The twist REP-105 puts in ``base_link``.
        """
        x, y, z, w = self._state[QUATERNION].tolist()
        vx, vy, vz = self._state[VELOCITY].tolist()
        return ((1.0 - 2.0 * (y * y + z * z)) * vx + 2.0 * (x * y + z * w) * vy
                + 2.0 * (x * z - y * w) * vz,
                2.0 * (x * y - z * w) * vx + (1.0 - 2.0 * (x * x + z * z)) * vy
                + 2.0 * (y * z + x * w) * vz,
                2.0 * (x * z + y * w) * vx + 2.0 * (y * z - x * w) * vy
                + (1.0 - 2.0 * (x * x + y * y)) * vz)
