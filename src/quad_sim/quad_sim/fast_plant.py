"""
The single-vehicle plant of the node graph and the offline runner, compiled: one call a step.

The same physics as :mod:`quad_sim.quadrotor` (rigid body, eqs. 1-2, Euler, quaternion
kinematics, first-order motors, ground contact at z = 0, classic RK4 at the physics step),
written on scalars in the order of operations of :func:`quad_sim.quadrotor.physics_step`
and compiled by numba (``cache=True``: compiled once per machine, then loaded from numba's
cache; no numpy call per step). :class:`FastQuadrotor` also takes the wrench itself: the
rotor allocation of :class:`quad_sim.rotor_allocation.RotorAllocation` (the inverse map,
squares clipped to ``[0, w_max^2]``, then the square root) and the clip of the commands to
``[0, w_max]`` run inside the same call. :func:`rotor_command` and :func:`physics_steps`
are also what the compiled batch kernel (``mission_runner.flight_kernel``) calls for every
row, so the node
graph's plant, the offline runner and the Monte Carlo fly one machine code; the state lives
in scalars through the steps (nothing stored to memory), which makes a physics step about
0.2 us. The batched numpy plant (:class:`quad_sim.quadrotor.QuadrotorBatch`) stays the
reference; a batch row and this plant agree to 1e-9 m (tested).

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
def _derivative(s, cmd, wind, c, ideal, ideal_thrust):
    """
    Return :func:`quad_sim.quadrotor.state_derivative` of ``s`` (a tuple of 17 floats).

    The result is a tuple of 17; ``ideal``: ``ideal_thrust`` (N) and no torque replace the
    rotors' wrench (the ideal attitude response). On scalars, so that nothing is stored to
    memory in the steps.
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
    return (vx, vy, vz,
            (thrust * bz_x + wind[0]) / m,
            (thrust * bz_y + wind[1]) / m,
            (thrust * bz_z + wind[2]) / m - g,
            qw * hx + qy * hz - qz * hy,
            qw * hy - qx * hz + qz * hx,
            qw * hz + qx * hy - qy * hx,
            -(qx * hx) - qy * hy - qz * hz,
            (tau_x - (jz - jy) * wy * wz) * c[_IX],
            (tau_y - (jx - jz) * wz * wx) * c[_IY],
            (tau_z - (jy - jx) * wx * wy) * c[_IZ],
            (cmd[0] - r1) * inv_tau,
            (cmd[1] - r2) * inv_tau,
            (cmd[2] - r3) * inv_tau,
            (cmd[3] - r4) * inv_tau)


@njit(cache=True)
def _stage(x, h, k):
    """Return the RK4 stage state x + h k (tuples of 17)."""
    return (
        x[0] + h * k[0], x[1] + h * k[1], x[2] + h * k[2], x[3] + h * k[3],
        x[4] + h * k[4], x[5] + h * k[5], x[6] + h * k[6], x[7] + h * k[7],
        x[8] + h * k[8], x[9] + h * k[9], x[10] + h * k[10], x[11] + h * k[11],
        x[12] + h * k[12], x[13] + h * k[13], x[14] + h * k[14], x[15] + h * k[15],
        x[16] + h * k[16])


@njit(cache=True)
def _rk4(x, k1, k2, k3, k4, sixth):
    """One component of x + (step / 6) (k1 + 2 (k2 + k3) + k4), in numpy's order."""
    return x + ((((k2 + k3) * 2.0) + k1) + k4) * sixth


@njit(cache=True)
def _combine(x, k1, k2, k3, k4, sixth):
    """Return the RK4 step from the four slopes (tuples of 17), the quaternion renormalised."""
    y = (
        _rk4(x[0], k1[0], k2[0], k3[0], k4[0], sixth),
        _rk4(x[1], k1[1], k2[1], k3[1], k4[1], sixth),
        _rk4(x[2], k1[2], k2[2], k3[2], k4[2], sixth),
        _rk4(x[3], k1[3], k2[3], k3[3], k4[3], sixth),
        _rk4(x[4], k1[4], k2[4], k3[4], k4[4], sixth),
        _rk4(x[5], k1[5], k2[5], k3[5], k4[5], sixth),
        _rk4(x[6], k1[6], k2[6], k3[6], k4[6], sixth),
        _rk4(x[7], k1[7], k2[7], k3[7], k4[7], sixth),
        _rk4(x[8], k1[8], k2[8], k3[8], k4[8], sixth),
        _rk4(x[9], k1[9], k2[9], k3[9], k4[9], sixth),
        _rk4(x[10], k1[10], k2[10], k3[10], k4[10], sixth),
        _rk4(x[11], k1[11], k2[11], k3[11], k4[11], sixth),
        _rk4(x[12], k1[12], k2[12], k3[12], k4[12], sixth),
        _rk4(x[13], k1[13], k2[13], k3[13], k4[13], sixth),
        _rk4(x[14], k1[14], k2[14], k3[14], k4[14], sixth),
        _rk4(x[15], k1[15], k2[15], k3[15], k4[15], sixth),
        _rk4(x[16], k1[16], k2[16], k3[16], k4[16], sixth))
    qx, qy, qz, qw = y[6], y[7], y[8], y[9]
    norm = math.sqrt(((qx * qx + qy * qy) + qz * qz) + qw * qw)
    return y[:6] + (qx / norm, qy / norm, qz / norm, qw / norm) + y[10:]


@njit(cache=True)
def rotor_command(thrust, tx, ty, tz, c, cmd):
    """
    Store in ``cmd`` (4) the rotor speed commands (rad/s) of a wrench.

    The wrench: ``thrust`` (N) and body torque ``tx, ty, tz`` (N m).
    :meth:`RotorAllocation.rotor_speeds`, clipped to [0, w_max].
    """
    wrench = (thrust, tx, ty, tz)
    for i in range(4):
        total = c[_INVERSE + 4 * i] * wrench[0]
        for j in range(1, 4):
            total = total + c[_INVERSE + 4 * i + j] * wrench[j]
        squared = min(max(total, 0.0), c[_W_MAX_SQUARED])
        cmd[i] = min(max(math.sqrt(squared), 0.0), c[_W_MAX])


@njit(cache=True)
def physics_steps(state, cmd, thrust, wind, c, step, steps, ideal, ideal_q):
    """
    Advance ``state`` (17) in place by ``steps`` physics steps of ``step`` s.

    The rotor speed commands ``cmd`` (4, rad/s) and ``wind`` (3, N) are held: RK4, then the
    ground (module docstring). ``ideal``: the ideal attitude response, attitude ``ideal_q``
    ([x, y, z, w]) and thrust ``thrust`` (N).
    """
    x = (state[0], state[1], state[2], state[3], state[4], state[5], state[6], state[7],
         state[8], state[9], state[10], state[11], state[12], state[13], state[14], state[15],
         state[16])
    u = (cmd[0], cmd[1], cmd[2], cmd[3])
    f = (wind[0], wind[1], wind[2])
    half = 0.5 * step
    sixth = step / 6.0
    for _ in range(steps):
        if c[_INSTANT] != 0.0:
            x = x[:13] + u
        if ideal:
            x = x[:6] + (ideal_q[0], ideal_q[1], ideal_q[2], ideal_q[3], 0.0, 0.0, 0.0) + x[13:]
        k1 = _derivative(x, u, f, c, ideal, thrust)
        k2 = _derivative(_stage(x, half, k1), u, f, c, ideal, thrust)
        k3 = _derivative(_stage(x, half, k2), u, f, c, ideal, thrust)
        k4 = _derivative(_stage(x, step, k3), u, f, c, ideal, thrust)
        free = _combine(x, k1, k2, k3, k4, sixth)
        if c[_GROUND] != 0.0:
            if x[2] == 0.0:   # resting on the ground: held unless the net force lifts it
                qx, qy = x[6], x[7]
                lift = thrust if ideal else _row_sum(c, 0, x[13] * x[13], x[14] * x[14],
                                                     x[15] * x[15], x[16] * x[16])
                vertical = lift * (1.0 - 2.0 * (qx * qx + qy * qy))
                if not vertical + f[2] - c[_MASS] * c[_GRAVITY] > 0.0:
                    free = x[:3] + (0.0, 0.0, 0.0) + x[6:10] + (0.0, 0.0, 0.0) + free[13:]
            if free[2] <= 0.0:   # on or below the ground: no downward speed
                free = free[:2] + (0.0,) + free[3:5] + (max(free[5], 0.0),) + free[6:]
        x = free
    for i in range(17):
        state[i] = x[i]


@njit(cache=True)
def _advance(state, thrust, torque, wind, c, step, steps, ideal_q):
    """
    Advance ``state`` in place by ``steps`` physics steps of ``step`` s under the held wrench.

    ``ideal_q`` (4, [x, y, z, w]) is the ideal attitude response's setpoint, or empty.
    """
    cmd = np.empty(4)
    rotor_command(thrust, torque[0], torque[1], torque[2], c, cmd)
    physics_steps(state, cmd, thrust, wind, c, step, steps, ideal_q.size == 4, ideal_q)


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
