"""The SMC waypoint guidance as one stateful object: state and waypoint in, setpoints out.

At each guidance tick k (time k T) it takes the measured position and velocity and the
active waypoint w_j. When w_j differs from the previous tick's (or on the first tick, or
after :meth:`SmcGuidance.restart`), a new reaching phase starts: k_{j-1} = k and
s_0 = s_k relative to the new waypoint (eqs. 12, 21), and condition (22) is judged for it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from smc_guidance.guidance_params import GuidanceConfig
from smc_guidance.sliding_mode import (
    Condition22, DiscreteModel, DisturbanceBounds, check_condition_22, control_input,
    reaching_reference, reference_state, sliding_variable)
from smc_guidance.thrust_attitude import CommandLimits, LimitFlags, thrust_and_attitude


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


class SmcGuidance:
    """Discrete-time quasi-sliding-mode guidance (Bartoszewicz reaching law, eqs. 20-23)."""

    def __init__(self, config: GuidanceConfig) -> None:
        self.config = config
        self.model = DiscreteModel.zoh(config.sampling_time)
        self.bounds = DisturbanceBounds.from_forces(
            config.disturbance_force_min, config.disturbance_force_max, config.mass, self.model)
        self.limits = CommandLimits(config.control_input_limit, config.max_tilt,
                                    config.thrust_min, config.thrust_max)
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
        tau = self.config.convergence_steps
        s_bar = reaching_reference(k, phase.k_start, phase.s_0, tau)
        s_bar_next = reaching_reference(k + 1, phase.k_start, phase.s_0, tau)
        u = control_input(self.model, x, x_ref, s_bar_next, self.bounds.d_0)
        u_applied, force, flags = self.limits.apply(u, self.config.mass, self.config.gravity)
        thrust, attitude = thrust_and_attitude(force, self.config.yaw_reference)
        return GuidanceCommand(k, s, s_bar, u, u_applied, force, thrust, attitude, flags,
                               new_phase)
