"""
The SMC waypoint guidance as one stateful object: state and waypoint in, setpoints out.

At each guidance tick k (time k T) it takes the measured position and velocity and the
active waypoint w_j. When w_j differs from the previous tick's (or on the first tick, or
after :meth:`SmcGuidance.restart`), a new reaching phase starts: k_{j-1} = k and
s_0 = s_k relative to the new waypoint (eqs. 12, 21), and condition (22) is judged for it.

:class:`SmcGuidanceBatch` is the same law for N missions at once (the vectorised Monte Carlo):
one reaching phase per mission in arrays, the maths in :func:`guidance_step`. The single
guidance computes the same equations on Python floats (:func:`guidance_step_floats`, about
ten times cheaper than numpy on 3-vectors) when no tilt or thrust limit is configured; the
two agree to 1e-9 (tested; LAPACK's solve of eq. 23 and numpy's trigonometry may differ from
the floats' in the last bit).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from smc_guidance.guidance_params import GuidanceConfig
from smc_guidance.sliding_mode import (check_condition_22, Condition22, control_input,
                                       DiscreteModel, DisturbanceBounds, reaching_reference,
                                       reference_state, sliding_variable)
from smc_guidance.thrust_attitude import (CommandLimits, limit_command, LimitFlags,
                                          thrust_and_attitude)


@dataclass(frozen=True)
class ReachingPhase:
    """One segment of the mission: pursuit of ``waypoint`` from tick ``k_start``."""

    k_start: int
    waypoint: np.ndarray
    s_0: np.ndarray
    condition_22: tuple[Condition22, ...]


@dataclass(frozen=True)
class GuidanceCommand:
    """Everything the guidance computed at tick ``k``."""

    k: int
    sliding_surface: np.ndarray       # s_k (eq. 12), m
    reaching_reference: np.ndarray    # s_bar_k (eq. 21), m
    control_input: np.ndarray         # u_k of eq. 23, m/s^2
    applied_control_input: np.ndarray  # u_k after the optional limits, m/s^2
    force: np.ndarray                 # F_bar applied (eq. 5), N, S_G
    thrust: float                     # |F_bar|, N
    attitude: np.ndarray              # setpoint quaternion [x, y, z, w], body to S_G
    limits: LimitFlags
    new_phase: ReachingPhase | None   # set when a reaching phase started at this tick


def smc_design(config: GuidanceConfig
               ) -> tuple[DiscreteModel, DisturbanceBounds, CommandLimits]:
    """
    Return what the law derives from its parameters once.

    The ZOH model (eqs. 6-10), the disturbance bounds d_0, delta_d (eqs. 14-18) and the optional
    command limits.
    """
    model = DiscreteModel.zoh(config.sampling_time)
    bounds = DisturbanceBounds.from_forces(
        config.disturbance_force_min, config.disturbance_force_max, config.mass, model)
    limits = CommandLimits(config.control_input_limit, config.max_tilt,
                           config.thrust_min, config.thrust_max)
    return model, bounds, limits


class SmcGuidance:
    """Discrete-time quasi-sliding-mode guidance (Bartoszewicz reaching law, eqs. 20-23)."""

    def __init__(self, config: GuidanceConfig) -> None:
        self.config = config
        self.model, self.bounds, self.limits = smc_design(config)
        self.phases: list[ReachingPhase] = []
        self._phase: ReachingPhase | None = None

    def restart(self) -> None:
        """Forget the current reaching phase: the next update starts one from where it is."""
        self._phase = None

    def update(self, k: int, position: np.ndarray, velocity: np.ndarray,
               waypoint: np.ndarray) -> GuidanceCommand:
        """Guidance step at tick ``k`` from r_G (m), r_G dot (m/s) and the active w_j (m)."""
        x = np.concatenate([position, velocity]).astype(float)
        x_ref = reference_state(waypoint)
        s = sliding_variable(x, x_ref)
        new_phase = None
        if self._phase is None or not np.array_equal(self._phase.waypoint, x_ref[:3]):
            new_phase = ReachingPhase(
                k, x_ref[:3].copy(), s,
                check_condition_22(s, self.config.convergence_steps, self.bounds.delta_d))
            self._phase = new_phase
            self.phases.append(new_phase)
        phase = self._phase
        step = (guidance_step_floats(self, k, x, x_ref, phase.k_start, phase.s_0)
                or guidance_step(self, k, x, x_ref, phase.k_start, phase.s_0))
        return GuidanceCommand(k, s, step.reaching_reference, step.control_input,
                               step.applied_control_input, step.force, float(step.thrust),
                               step.attitude, LimitFlags(*step.limited.tolist()), new_phase)


@dataclass(frozen=True)
class GuidanceStep:
    """What eqs. 21, 23, 5 and Section 3.5 give at one tick, for one mission or a batch."""

    reaching_reference: np.ndarray     # s_bar_k (eq. 21), m, (..., 3)
    control_input: np.ndarray          # u_k of eq. 23, m/s^2, (..., 3)
    applied_control_input: np.ndarray  # u_k after the optional limits, m/s^2, (..., 3)
    force: np.ndarray                  # F_bar applied (eq. 5), N, (..., 3)
    thrust: np.ndarray                 # |F_bar|, N, (...)
    attitude: np.ndarray               # setpoint quaternion [x, y, z, w], (..., 4)
    limited: np.ndarray                # (..., 3) bool: [u bound, tilt, thrust range] acted


def guidance_step(law: 'SmcGuidance | SmcGuidanceBatch', k: int, x: np.ndarray,
                  x_ref: np.ndarray, k_start: int | np.ndarray, s_0: np.ndarray
                  ) -> GuidanceStep:
    """
    Return the law at tick ``k`` in the reaching phase (``k_start``, ``s_0``) towards ``x_ref``.

    x = [r_G, r_G dot] (m, m/s) and x_bar (eq. 12) are (6,) or (N, 6), ``k_start`` and
    ``s_0`` a tick and (3,) or (N,) and (N, 3); the reference is constant within a phase, so
    x_bar_{k+1} = x_bar_k in eq. 23.
    """
    config = law.config
    tau = config.convergence_steps
    s_bar = reaching_reference(k, k_start, s_0, tau)
    s_bar_next = reaching_reference(k + 1, k_start, s_0, tau)
    u = control_input(law.model, x, x_ref, s_bar_next, law.bounds.d_0)
    u_applied, force, flags = limit_command(law.limits, u, config.mass, config.gravity)
    thrust, attitude = thrust_and_attitude(force, config.yaw_reference)
    return GuidanceStep(s_bar, u, u_applied, force, np.asarray(thrust), attitude, flags)


def guidance_step_floats(law: SmcGuidance, k: int, x: np.ndarray, x_ref: np.ndarray,
                         k_start: int, s_0: np.ndarray) -> GuidanceStep | None:
    """
    :func:`guidance_step` of one mission on Python floats; None where it does not apply.

    (a tilt or thrust limit configured, or F_bar along the heading), the numpy path then.

    Eq. 21 per axis, eq. 23 with sigma^T A = [I (T+1) I] and sigma^T B = (T^2/2 + T) I
    (diagonal, so the solve is a division), eq. 5, the per-axis u bound, then Section 3.5:
    z_b = F_bar / |F_bar|, y_b = z_b x heading / |.|, x_b = y_b x z_b and the quaternion of
    [x_b y_b z_b] by Shepperd's method (:func:`quad_common.rotations.matrix_to_quat`).
    """
    config, limits = law.config, law.limits
    if limits.max_tilt > 0.0 or limits.thrust_min > 0.0 or limits.thrust_max > 0.0:
        return None
    t = law.model.sampling_time
    px, py, pz, vx, vy, vz = x.tolist()
    w = x_ref[:3].tolist()
    s0 = np.asarray(s_0, dtype=float).tolist()
    tau = np.asarray(config.convergence_steps, dtype=float).tolist()
    d_0 = law.bounds.d_0.tolist()
    gain = 0.5 * t * t + t                       # sigma^T B, diagonal
    bounds = limits.control_input_limit.tolist()
    mass, g = config.mass, config.gravity
    s_bar, u, u_applied, force = [], [], [], []
    flagged = False
    for i, (p, v) in enumerate(((px, vx), (py, vy), (pz, vz))):
        remaining = (tau[i] + k_start) - k
        s_bar.append(remaining / tau[i] * s0[i] if remaining > 0.0 else 0.0)
        after = remaining - 1.0                  # eq. 21 at k + 1
        s_bar_next = after / tau[i] * s0[i] if after > 0.0 else 0.0
        u_i = (((s_bar_next - (p + (t + 1.0) * v)) + w[i]) - d_0[i]) / gain   # eq. 23
        bound = bounds[i] if bounds[i] > 0.0 else math.inf
        limited = min(max(u_i, -bound), bound)
        flagged = flagged or limited != u_i
        up = g if i == 2 else 0.0
        f_i = mass * (limited + up)              # eq. 5
        u.append(u_i)
        force.append(f_i)
        u_applied.append(f_i / mass - up)
    fx, fy, fz = force
    thrust = math.sqrt((fx * fx + fy * fy) + fz * fz)
    zx, zy, zz = (fx / thrust, fy / thrust, fz / thrust) if thrust > 1e-12 else (0.0, 0.0, 1.0)
    hx, hy = math.cos(config.yaw_reference), math.sin(config.yaw_reference)
    yx, yy, yz = -zz * hy, zz * hx, zx * hy - zy * hx       # z_b x heading
    y_norm = math.sqrt((yx * yx + yy * yy) + yz * yz)
    if y_norm < 1e-9:
        return None
    yx, yy, yz = yx / y_norm, yy / y_norm, yz / y_norm
    xx, xy, xz = yy * zz - yz * zy, yz * zx - yx * zz, yx * zy - yy * zx   # y_b x z_b
    attitude = _shepperd(xx, yx, zx, xy, yy, zy, xz, yz, zz)
    return GuidanceStep(np.array(s_bar), np.array(u), np.array(u_applied), np.array(force),
                        np.asarray(thrust), attitude, np.array([flagged, False, False]))


def _shepperd(m00: float, m01: float, m02: float, m10: float, m11: float, m12: float,
              m20: float, m21: float, m22: float) -> np.ndarray:
    """[x, y, z, w], w >= 0, of a rotation matrix, the branches of ``matrix_to_quat``."""
    trace = m00 + m11 + m22
    if trace > 0.0:
        r = 2.0 * math.sqrt(1.0 + (m00 + m11 + m22))
        q = ((m21 - m12) / r, (m02 - m20) / r, (m10 - m01) / r, 0.25 * r)
    elif m00 > m11 and m00 > m22:
        r = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = (0.25 * r, (m01 + m10) / r, (m02 + m20) / r, (m21 - m12) / r)
    elif m11 > m22:
        r = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((m01 + m10) / r, 0.25 * r, (m12 + m21) / r, (m02 - m20) / r)
    else:
        r = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((m02 + m20) / r, (m12 + m21) / r, 0.25 * r, (m10 - m01) / r)
    x, y, z, w = q
    norm = math.sqrt(((x * x + y * y) + z * z) + w * w)
    sign = -1.0 if w / norm < 0.0 else 1.0
    return np.array([sign * x / norm, sign * y / norm, sign * z / norm, sign * w / norm])


@dataclass(frozen=True)
class GuidanceBatchCommand:
    """Everything :class:`SmcGuidanceBatch` computed at tick ``k`` for its N missions."""

    k: int
    sliding_surface: np.ndarray        # s_k (eq. 12), m, (N, 3)
    reaching_reference: np.ndarray     # s_bar_k (eq. 21), m, (N, 3)
    control_input: np.ndarray          # u_k of eq. 23, m/s^2, (N, 3)
    applied_control_input: np.ndarray  # u_k after the optional limits, m/s^2, (N, 3)
    force: np.ndarray                  # F_bar applied (eq. 5), N, S_G, (N, 3)
    thrust: np.ndarray                 # |F_bar|, N, (N,)
    attitude: np.ndarray               # setpoint quaternions [x, y, z, w], (N, 4)
    limited: np.ndarray                # (N, 3) bool: [u bound, tilt, thrust range] acted
    new_phase: np.ndarray              # (N,) bool: a reaching phase started at this tick


class SmcGuidanceBatch:
    """
    :class:`SmcGuidance` for N missions at once: one reaching phase per mission.

    ``update(k, positions, velocities, waypoints)`` takes (N, 3) arrays (m, m/s, m) and
    returns a :class:`GuidanceBatchCommand`. A mission starts a new reaching phase on its
    first tick and whenever its waypoint changes (k_{j-1} = k, s_0 = s_k, eq. 21), as the
    single law does. Rows are independent: a finished mission may keep being passed.
    """

    def __init__(self, config: GuidanceConfig, n: int) -> None:
        self.config = config
        self.model, self.bounds, self.limits = smc_design(config)
        self.n = int(n)
        self.phase_waypoint = np.full((self.n, 3), np.nan)  # w_j of each phase (NaN: none)
        self.k_start = np.zeros(self.n, dtype=np.int64)     # k_{j-1}, ticks
        self.s_0 = np.zeros((self.n, 3))                    # s at k_{j-1}, m

    def restart(self, mask: np.ndarray | None = None) -> None:
        """Forget the reaching phase of the missions in ``mask`` (all when omitted)."""
        rows = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self.phase_waypoint[rows] = np.nan

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the missions ``rows`` (indices, in their order): the batch shrinks."""
        rows = np.asarray(rows, dtype=np.intp)
        self.phase_waypoint = self.phase_waypoint[rows]
        self.k_start = self.k_start[rows]
        self.s_0 = self.s_0[rows]
        self.n = len(rows)

    def update(self, k: int, positions: np.ndarray, velocities: np.ndarray,
               waypoints: np.ndarray) -> GuidanceBatchCommand:
        """Guidance step at tick ``k`` for every mission: r_G, r_G dot, w_j, each (N, 3)."""
        x = np.concatenate([positions, velocities], axis=-1).astype(float)
        x_ref = reference_state(waypoints)
        s = sliding_variable(x, x_ref)
        new = ~np.all(self.phase_waypoint == x_ref[:, :3], axis=-1)
        if new.any():
            self.phase_waypoint[new] = x_ref[new, :3]
            self.k_start[new] = k
            self.s_0[new] = s[new]
        step = guidance_step(self, k, x, x_ref, self.k_start, self.s_0)
        return GuidanceBatchCommand(k, s, step.reaching_reference, step.control_input,
                                    step.applied_control_input, step.force, step.thrust,
                                    step.attitude, step.limited, new)
