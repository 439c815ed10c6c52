"""The SMC waypoint guidance as one stateful object: state and waypoint in, setpoints out.

At each guidance tick k (time k T) it takes the measured position and velocity and the
active waypoint w_j. When w_j differs from the previous tick's (or on the first tick, or
after :meth:`SmcGuidance.restart`), a new reaching phase starts: k_{j-1} = k and
s_0 = s_k relative to the new waypoint (eqs. 12, 21), and condition (22) is judged for it.

:class:`SmcGuidanceBatch` is the same law for N missions at once (the vectorised Monte Carlo):
one reaching phase per mission in arrays, the maths in :func:`guidance_step`, which both
classes call, so row i of a batch equals the single guidance fed row i's inputs, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from smc_guidance.guidance_params import GuidanceConfig
from smc_guidance.sliding_mode import (
    Condition22, DiscreteModel, DisturbanceBounds, check_condition_22, control_input,
    reaching_reference, reference_state, sliding_variable)
from smc_guidance.thrust_attitude import (
    CommandLimits, LimitFlags, limit_command, thrust_and_attitude)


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
    """What the law derives from its parameters once: the ZOH model (eqs. 6-10), the
    disturbance bounds d_0, delta_d (eqs. 14-18) and the optional command limits."""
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
        step = guidance_step(self, k, x, x_ref, phase.k_start, phase.s_0)
        return GuidanceCommand(k, s, step.reaching_reference, step.control_input,
                               step.applied_control_input, step.force, float(step.thrust),
                               step.attitude, LimitFlags(*(bool(f) for f in step.limited)),
                               new_phase)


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
    """The law at tick ``k`` in the reaching phase (``k_start``, ``s_0``) towards ``x_ref``.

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
    """:class:`SmcGuidance` for N missions at once: one reaching phase per mission.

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
