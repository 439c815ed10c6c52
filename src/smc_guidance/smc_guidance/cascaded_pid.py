"""
Cascaded PID position controller of the kind PX4 flies: the baseline for the SMC.

PX4's multicopter position controller (``mc_pos_control``, ``PositionControl.cpp``) is a
cascade: a P law on the position error gives a velocity setpoint, saturated at the speed
limits, and a PID law on the velocity error gives an acceleration setpoint. This module is
that cascade behind our guidance interface: it runs at the guidance ticks (every T), takes
what :class:`smc_guidance.guidance_law.SmcGuidance` takes (r_G, r_G dot and the active
waypoint w_j) and returns the same :class:`GuidanceCommand`; its force goes through the SMC's
own optional limits and thrust/attitude conversion (``thrust_attitude.limit_command``, i.e.
``CommandLimits.apply``, and ``thrust_and_attitude``, Section 3.5). Units: m, m/s, m/s^2, N, s;
vectors in S_G (ENU, z up; PX4 is NED, so its "up" limit bounds +z here).

Equations at tick k (per axis; the gains are [xy, xy, z]):

    e_k     = w_j - r_k                                 position error, m
    v_sp    = K_p e_k, then |v_sp,xy| <= V_xy (the horizontal vector scaled, its direction
              kept, as PX4 does) and -V_dn <= v_sp,z <= V_up                       m/s
    e_v     = v_sp - v_k                                velocity error, m/s
    a_d     = (v_k - v_{k-1}) / T, 0 on the first tick  measured velocity change, m/s^2
    a_sp    = K_v e_v + I_k - K_d a_d                   acceleration setpoint: the u of eq. 5
    u_app, F_bar = limits(a_sp)                         F_bar = m (u_app - g_G), N (eq. 5)
    I_{k+1} = clip(I_k + K_i (e_v - (2 / K_v)(a_sp - u_app)) T, -I_max, I_max)

Gravity is fed forward exactly, through eq. 5 with the model mass m: the hover thrust is m g
(PX4 scales by its hover-thrust estimate MPC_THR_HOVER instead, which has no role here), and
the attitude follows F_bar itself (PX4 by default tilts for the horizontal acceleration at
1 g, MPC_ACC_DECOUPLE). The integrator enters a_sp at tick k and is then advanced with that
tick's error (PX4's order). Anti-windup, two parts: the tracking term (2 / K_v)(a_sp - u_app)
unwinds the integrator while a configured limit clips the command (Rundqwist's anti-reset
windup, PX4's horizontal scheme with PX4's gain 2 / K_v; we use it on z too, where PX4 stops
integrating instead), and the clamp |I_i| <= I_max (PX4 clamps the vertical integrator at g).
The derivative acts on the measured velocity change over one tick, never on the setpoint
(PX4 differentiates the velocity estimate with a 5 Hz low-pass, MPC_VELD_LP: the Nyquist
frequency of a 10 Hz loop, so no filter here). No trajectory generator and no velocity
feed-forward: the setpoint is the active waypoint itself, switched by the detection sphere
(eq. 19), exactly what the SMC gets.

For comparability, ``GuidanceCommand.sliding_surface`` holds s = (r - w_j) + v (eq. 12 with
sigma = [I3 I3]^T; this law does not drive it to zero), ``reaching_reference`` zeros and
``control_input`` a_sp (m/s^2) before the limits, the u of eq. 5. A :class:`ReachingPhase`
with ``condition_22 = ()`` (condition (22) does not apply) is recorded at every waypoint
switch, so the offline runner's summary and the node's log work unchanged. A switch does not
reset the integrator (nor does PX4's); :meth:`CascadedPid.restart` does.

Batched use (the vectorised Monte Carlo). The maths is in pure functions
(:func:`velocity_setpoint`, :func:`velocity_change`, :func:`acceleration_setpoint`,
:func:`integrator_step`) that broadcast over leading axes of (..., 3) arrays, with element-wise
operations only, so a row's result does not depend on the batch around it.
:class:`BatchedCascadedPid` holds N missions' state (integrator, last velocity)::

    pid = BatchedCascadedPid(PidConfig.from_params(values), n=N)
    step = pid.update(k, positions, velocities, waypoints)  # each (N, 3): m, m/s, m
    step.force                   # (N, 3) F_bar after the limits, N, S_G
    step.thrust                  # (N,)   |F_bar|, N
    step.attitude                # (N, 4) attitude setpoints [x, y, z, w], body to S_G
    step.control_input           # (N, 3) a_sp before the limits (u of eq. 5), m/s^2
    step.applied_control_input   # (N, 3) after the limits, m/s^2
    step.velocity_setpoint       # (N, 3) v_sp, m/s
    step.sliding_surface         # (N, 3) s = (r - w_j) + v, m
    step.limited                 # (N, 3) bool: [u bound, tilt, thrust range] acted
    pid.restart(mask)            # zero the integrator and derivative memory of the rows in
                                 # mask ((N,) bool; every row when omitted)
    pid.config.yaw_reference     # the heading the attitudes were made for, rad

Call ``update`` once per tick with all N rows: it advances every row's state (finished
missions may keep being passed; rows are independent). ``k`` is taken for interface parity
and not used (the law is time invariant). :class:`CascadedPid` is a batch of one, so row i of
a batch equals a single controller fed row i's inputs (tested, bit for bit).

Tuning for this vehicle (m = 1 kg, Table 1 motors, attitude PD K_p 40 / K_d 2 at 100 Hz,
T = 0.1 s). Targets fixed before the search: every waypoint passed without overshoot beyond
the wind's noise (<= 0.03 m past it along its segment), the paper mission completed in the
SMC's time (33.3 s on seed 0) within 0.5 s, stable under the paper's wind; then the smallest
cross-track error (RMS distance to the polyline O w_1 ... w_5 at 100 Hz). Search space: PX4's
documented ranges for the gains. Seeds 0-4 for tuning, 5-9 held out.

1. PX4's defaults as they are (MPC_XY_P 0.95, MPC_XY_VEL_P/I/D_ACC 1.8 / 0.4 / 0.2,
   MPC_Z_P 1.0, MPC_Z_VEL_P/I/D_ACC 4.0 / 2.0 / 0, MPC_XY_VEL_MAX 12, MPC_Z_VEL_MAX_UP/DN
   3 / 1.5 m/s): the mission completes in 11.2 s with 0.39 m of overshoot at the corners and
   32 deg of tilt; PX4 never meets a 3 m step setpoint, its trajectory generator feeds
   jerk-limited setpoints at cruise speed.
2. What 10 Hz allows. PX4 runs this loop at every local-position estimate (dt clamped to
   2..40 ms in ``MulticopterPositionControl.cpp``), here every 0.1 s behind a zero-order hold,
   the attitude loop (slow pole 25.6 rad/s) and the motor lag (0.01 s). On eq. 6 the velocity
   loop's pole is 1 - K_v T (unstable for K_v T >= 2, refused by the config): PX4's K_v (0.18
   and 0.4 per tick) are well inside. The derivative on a one-tick difference adds a real
   negative pole (-0.23 on eq. 6 for K_d = 0.2): a Nyquist-rate mode, damped, no filter
   possible at 10 Hz.
3. Speed limits set the pace (the P law alone would start a 3 m leg at K_p x 3 m/s): one
   bound V for all axes, 0.5 m/s being the SMC's peak speed. V = 0.42 m/s gives the SMC's
   33.3 s (V = 0.5: 28.9 s, same errors).
4. A grid on the full plant (K_p,xy 0.4..1.2, K_v,xy 1.2..3.5, K_i,xy 0.1, 0.4, K_d,xy
   0.1..0.4, K_p,z 0.8..1.5, K_v,z 4, 6, K_d,z 0, 0.2): a larger K_v cuts the corners more
   (cross-track up), K_d acts as a smaller K_v, the z gains hardly matter. Best under the
   targets on seeds 0-4: K_p,xy = 0.8, the rest PX4's (cross-track 0.105 m, overshoot
   0.017 m); on the held-out seeds its overshoot reached 0.031 m past w_4: after w_4 the
   remaining 0.5 m of x is flown unsaturated, where the cascade has 8 % of step overshoot on
   eq. 6. So a design rule joined the targets: a step response on eq. 6 that never passes
   the waypoint, as the SMC's on its sliding line; it holds for K_p,xy <= 0.5 with PX4's
   K_v, K_i and K_d (<= 0.6 with K_d = 0). Among those the cross-track RMS is 0.124-0.131 m (within
   the seeds' noise); taken: the one closest to PX4, K_p,xy = 0.5.

Result (paper mission, wind seeds 0-9, offline runner's plant; SMC with Table 2): mission
time 33.4 s (SMC 33.0), cross-track RMS median 0.124 m (SMC 0.062), max 0.29 m (SMC 0.21),
overshoot 0.000 m on every seed (SMC <= 0.014), |u| RMS 0.26 m/s^2 (SMC 0.36), total
variation of u 41 m/s^2 (SMC 139). The cross-track gap is structural: after each switch the
isotropic P law heads straight for the new waypoint and cuts the corner along the chord,
where the SMC closes each axis on its own sliding line. Stable and complete at 2x and 5x the
paper's wind (bounds and standard deviation; seeds 0 and 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from quad_common.params import ConfigError, ParamSpec, resolve
from smc_guidance.guidance_law import GuidanceCommand, ReachingPhase
from smc_guidance.guidance_params import GuidanceConfig
from smc_guidance.sliding_mode import reference_state, sliding_variable
from smc_guidance.thrust_attitude import (CommandLimits, limit_command, LimitFlags,
                                          thrust_and_attitude)

_TINY = 1e-12  # m/s: a horizontal velocity setpoint below this has no direction to keep


def _gain(name: str, default: float, unit: str, description: str, source: str,
          maximum: float, minimum: float = 0.0, strict: bool = True) -> ParamSpec:
    return ParamSpec(name, default, unit, description, source, minimum=minimum,
                     exclusive_minimum=strict, maximum=maximum)


PID_PARAMS: tuple[ParamSpec, ...] = (
    _gain('pid_xy_p', 0.5, '1/s',
          'horizontal position gain K_p,xy: velocity setpoint per m of error',
          'ours (tuned; PX4 MPC_XY_P default 0.95)', 10.0),
    _gain('pid_z_p', 1.0, '1/s', 'vertical position gain K_p,z', 'PX4 MPC_Z_P default', 10.0),
    _gain('pid_xy_vel_p', 1.8, '1/s',
          'horizontal velocity gain K_v,xy: acceleration per m/s of error, < 2/T',
          'PX4 MPC_XY_VEL_P_ACC default', 100.0),
    _gain('pid_z_vel_p', 4.0, '1/s', 'vertical velocity gain K_v,z, < 2/T',
          'PX4 MPC_Z_VEL_P_ACC default', 100.0),
    _gain('pid_xy_vel_i', 0.4, '1/s^2', 'horizontal velocity integral gain K_i,xy',
          'PX4 MPC_XY_VEL_I_ACC default', 100.0, strict=False),
    _gain('pid_z_vel_i', 2.0, '1/s^2', 'vertical velocity integral gain K_i,z',
          'PX4 MPC_Z_VEL_I_ACC default', 100.0, strict=False),
    _gain('pid_xy_vel_d', 0.2, '-',
          'horizontal derivative gain K_d,xy on the measured velocity change over one tick',
          'PX4 MPC_XY_VEL_D_ACC default', 10.0, strict=False),
    _gain('pid_z_vel_d', 0.0, '-', 'vertical derivative gain K_d,z (as pid_xy_vel_d)',
          'PX4 MPC_Z_VEL_D_ACC default', 10.0, strict=False),
    _gain('pid_xy_vel_max', 0.42, 'm/s', 'bound V_xy on the horizontal speed setpoint',
          "ours (the SMC's mission time; PX4 MPC_XY_VEL_MAX default 12)", 50.0),
    _gain('pid_z_vel_max_up', 0.42, 'm/s', 'bound V_up on the climb-rate setpoint',
          'ours (as pid_xy_vel_max; PX4 MPC_Z_VEL_MAX_UP default 3)', 20.0),
    _gain('pid_z_vel_max_dn', 0.42, 'm/s', 'bound V_dn on the descent-rate setpoint',
          'ours (as pid_xy_vel_max; PX4 MPC_Z_VEL_MAX_DN default 1.5)', 20.0),
    _gain('pid_xy_int_limit', 2.0, 'm/s^2',
          'clamp I_max,xy of each horizontal integrator, 0 = integrator off', 'ours', 100.0,
          strict=False),
    _gain('pid_z_int_limit', 9.81, 'm/s^2',
          'clamp I_max,z of the vertical integrator, 0 = integrator off',
          'PX4 PositionControl.cpp (g)', 100.0, strict=False),
)
"""The PID's parameters on ``smc_guidance_node`` (prefix ``pid_``). Besides these it uses the
node's ``sampling_time``, ``gravity``, ``mass``, ``yaw_reference`` and the optional limits
``control_input_limit``, ``max_tilt``, ``thrust_min``, ``thrust_max`` (GUIDANCE_PARAMS), so both
controllers fly under the same limits; PX4's MPC_TILTMAX_AIR (45 deg) is ``max_tilt: 0.785``."""


@dataclass(frozen=True)
class PidConfig:
    """Validated PID gains (per axis [x, y, z]), limits and the shared guidance values."""

    sampling_time: float
    gravity: float
    mass: float
    yaw_reference: float
    limits: CommandLimits
    position_gain: np.ndarray       # K_p, 1/s
    velocity_gain: np.ndarray       # K_v, 1/s
    integral_gain: np.ndarray       # K_i, 1/s^2
    derivative_gain: np.ndarray     # K_d, -
    max_horizontal_speed: float     # V_xy, m/s
    max_climb_rate: float           # V_up, m/s
    max_descent_rate: float         # V_dn, m/s
    integrator_limit: np.ndarray    # I_max, m/s^2

    @classmethod
    def from_params(cls, values: Mapping[str, Any], owner: str = 'smc_guidance_node'
                    ) -> 'PidConfig':
        """Validate ``values`` (defaults filled in): the PID's and the shared guidance values."""
        shared = GuidanceConfig.from_params(values, owner)
        v = resolve(PID_PARAMS, values, owner)
        for axis in ('xy', 'z'):
            name = f'pid_{axis}_vel_p'
            if v[name] * shared.sampling_time >= 2.0:
                raise ConfigError(
                    f'{owner}.{name}: expected < 2 / sampling_time '
                    f'({2.0 / shared.sampling_time:g} 1/s: beyond it the velocity loop is '
                    f'unstable even on the ideal model), got {v[name]:g}')

        def per_axis(stem: str) -> np.ndarray:
            return np.array([v[f'pid_xy_{stem}'], v[f'pid_xy_{stem}'], v[f'pid_z_{stem}']])

        return cls(
            sampling_time=shared.sampling_time, gravity=shared.gravity, mass=shared.mass,
            yaw_reference=shared.yaw_reference,
            limits=CommandLimits(shared.control_input_limit, shared.max_tilt,
                                 shared.thrust_min, shared.thrust_max),
            position_gain=per_axis('p'), velocity_gain=per_axis('vel_p'),
            integral_gain=per_axis('vel_i'), derivative_gain=per_axis('vel_d'),
            max_horizontal_speed=v['pid_xy_vel_max'], max_climb_rate=v['pid_z_vel_max_up'],
            max_descent_rate=v['pid_z_vel_max_dn'], integrator_limit=per_axis('int_limit'))


# --- The law as pure functions, broadcasting over leading axes of (..., 3) arrays ----------

def velocity_setpoint(position_error: np.ndarray, position_gain: np.ndarray,
                      max_horizontal: float, max_up: float, max_down: float) -> np.ndarray:
    """v_sp = K_p e, horizontal part scaled to |v_sp,xy| <= V_xy, z clipped to [-V_dn, V_up]."""
    v = position_gain * np.asarray(position_error, dtype=float)
    horizontal = np.hypot(v[..., 0], v[..., 1])
    scale = np.where(horizontal > max_horizontal,
                     max_horizontal / np.maximum(horizontal, _TINY), 1.0)
    out = np.empty_like(v)
    out[..., :2] = v[..., :2] * scale[..., None]
    out[..., 2] = np.clip(v[..., 2], -max_down, max_up)
    return out


def velocity_change(velocity: np.ndarray, previous_velocity: np.ndarray,
                    has_previous: np.ndarray, sampling_time: float) -> np.ndarray:
    """a_d = (v_k - v_{k-1}) / T where ``has_previous`` (shape (...)) is set, else 0 (m/s^2)."""
    rate = (np.asarray(velocity, dtype=float) - previous_velocity) / sampling_time
    return np.where(np.asarray(has_previous)[..., None], rate, 0.0)


def acceleration_setpoint(velocity_error: np.ndarray, integrator: np.ndarray,
                          velocity_rate: np.ndarray, velocity_gain: np.ndarray,
                          derivative_gain: np.ndarray) -> np.ndarray:
    """a_sp = K_v e_v + I - K_d a_d (m/s^2): the u of eq. 5, gravity excluded."""
    return velocity_gain * velocity_error + integrator - derivative_gain * velocity_rate


def integrator_step(integrator: np.ndarray, velocity_error: np.ndarray,
                    clipped_excess: np.ndarray, integral_gain: np.ndarray,
                    velocity_gain: np.ndarray, sampling_time: float,
                    limit: np.ndarray) -> np.ndarray:
    """
    I_{k+1} = clip(I_k + K_i (e_v - (2 / K_v) (a_sp - u_app)) T, -I_max, I_max).

    ``clipped_excess`` is a_sp - u_app, what the command limits removed (0 when none acted).
    """
    tracked = velocity_error - 2.0 / velocity_gain * clipped_excess
    return np.clip(integrator + integral_gain * tracked * sampling_time, -limit, limit)


# --- State holders ---------------------------------------------------------------------------

@dataclass(frozen=True)
class PidBatchStep:
    """What :meth:`BatchedCascadedPid.update` computed for N missions at one tick."""

    velocity_setpoint: np.ndarray      # (N, 3) v_sp, m/s
    control_input: np.ndarray          # (N, 3) a_sp before the limits (u of eq. 5), m/s^2
    applied_control_input: np.ndarray  # (N, 3) after the limits, m/s^2
    force: np.ndarray                  # (N, 3) F_bar, N, S_G
    thrust: np.ndarray                 # (N,) |F_bar|, N
    attitude: np.ndarray               # (N, 4) setpoint quaternions [x, y, z, w], body to S_G
    sliding_surface: np.ndarray        # (N, 3) s = (r - w) + v (eq. 12), m
    limited: np.ndarray                # (N, 3) bool: [u bound, tilt, thrust range] acted


class BatchedCascadedPid:
    """The cascaded PID for N missions at once: integrator and last velocity per mission."""

    def __init__(self, config: PidConfig, n: int) -> None:
        self.config = config
        self.n = int(n)
        self.integrator = np.zeros((self.n, 3))          # I, m/s^2
        self.previous_velocity = np.zeros((self.n, 3))   # v_{k-1}, m/s
        self.has_previous = np.zeros(self.n, dtype=bool)

    def restart(self, mask: np.ndarray | None = None) -> None:
        """Zero the integrator and forget the last velocity of the rows in ``mask`` (all rows)."""
        rows = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self.integrator[rows] = 0.0
        self.previous_velocity[rows] = 0.0
        self.has_previous[rows] = False

    def update(self, k: int, position: np.ndarray, velocity: np.ndarray,
               waypoint: np.ndarray) -> PidBatchStep:
        """One tick for every mission from r_G (m), r_G dot (m/s), w_j (m), each (N, 3)."""
        c = self.config
        position = np.asarray(position, dtype=float)
        velocity = np.asarray(velocity, dtype=float)
        waypoint = np.asarray(waypoint, dtype=float)
        v_sp = velocity_setpoint(waypoint - position, c.position_gain,
                                 c.max_horizontal_speed, c.max_climb_rate, c.max_descent_rate)
        v_error = v_sp - velocity
        rate = velocity_change(velocity, self.previous_velocity, self.has_previous,
                               c.sampling_time)
        a_sp = acceleration_setpoint(v_error, self.integrator, rate, c.velocity_gain,
                                     c.derivative_gain)
        applied, force, flags = limit_command(c.limits, a_sp, c.mass, c.gravity)
        thrust, attitude = thrust_and_attitude(force, c.yaw_reference)
        # what the limits removed; exactly 0 where none acted (u_app = F_bar / m + g_G
        # round-trips u only to rounding)
        excess = np.where(flags.any(axis=-1)[..., None], a_sp - applied, 0.0)
        self.integrator = integrator_step(self.integrator, v_error, excess,
                                          c.integral_gain, c.velocity_gain, c.sampling_time,
                                          c.integrator_limit)
        self.previous_velocity = velocity.copy()
        self.has_previous = np.ones(self.n, dtype=bool)
        surface = (position - waypoint) + velocity  # sigma^T (x - x_bar), eq. 12
        return PidBatchStep(v_sp, a_sp, applied, force, thrust, attitude, surface, flags)


class CascadedPid:
    """One mission's cascaded PID with the guidance interface of :class:`SmcGuidance`."""

    def __init__(self, config: PidConfig) -> None:
        self.config = config
        self.limits = config.limits
        self._batch = BatchedCascadedPid(config, 1)
        self.phases: list[ReachingPhase] = []
        self._waypoint: np.ndarray | None = None
        self.velocity_setpoint = np.zeros(3)  # v_sp of the last tick, m/s

    @property
    def integrator(self) -> np.ndarray:
        """I (m/s^2), the value the next tick's a_sp will use."""
        return self._batch.integrator[0].copy()

    def restart(self) -> None:
        """Zero the integrator and the derivative memory; the next tick starts a new segment."""
        self._batch.restart()
        self._waypoint = None

    def update(self, k: int, position: np.ndarray, velocity: np.ndarray,
               waypoint: np.ndarray) -> GuidanceCommand:
        """Control step at tick ``k`` from r_G (m), r_G dot (m/s) and the active w_j (m)."""
        x = np.concatenate([position, velocity]).astype(float)
        x_ref = reference_state(waypoint)
        step = self._batch.update(k, x[None, :3], x[None, 3:], x_ref[None, :3])
        new_phase = None
        if self._waypoint is None or not np.array_equal(self._waypoint, x_ref[:3]):
            self._waypoint = x_ref[:3].copy()
            new_phase = ReachingPhase(k, x_ref[:3].copy(), sliding_variable(x, x_ref), ())
            self.phases.append(new_phase)
        self.velocity_setpoint = step.velocity_setpoint[0]
        flags = LimitFlags(*(bool(f) for f in step.limited[0]))
        return GuidanceCommand(k, step.sliding_surface[0], np.zeros(3), step.control_input[0],
                               step.applied_control_input[0], step.force[0],
                               float(step.thrust[0]), step.attitude[0], flags, new_phase)


__all__ = ['PID_PARAMS', 'PidConfig', 'PidBatchStep', 'BatchedCascadedPid', 'CascadedPid',
           'velocity_setpoint', 'velocity_change', 'acceleration_setpoint', 'integrator_step']
