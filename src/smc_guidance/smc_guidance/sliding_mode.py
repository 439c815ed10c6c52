"""
Discrete-time quasi-sliding-mode guidance law (Section 3, eqs. 5-23).

Units: positions m, velocities m/s, control input u m/s^2, forces N, time steps in samples
of the sampling time T (s). All vectors are in the ground frame S_G (ENU, z up).

Every function takes one mission's vectors (x (6,), u (3,), ...) or a batch with leading
axes (x (N, 6), k_start (N,), ...), the components on the last axis; the matrix products are
written out element-wise (:func:`quad_common.vectors.matvec_last`), so row i of a batch is
bit for bit the single call on row i.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from quad_common.vectors import matvec_last

I3 = np.eye(3)
Z3 = np.zeros((3, 3))
SIGMA = np.vstack([I3, I3])
"""sigma = [I3 I3]^T of eq. 12: s = position error + velocity error per axis."""


@dataclass(frozen=True)
class DiscreteModel:
    """ZOH discretisation of the double integrator (eqs. 6-10) for sampling time ``T`` (s)."""

    sampling_time: float
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    @classmethod
    def zoh(cls, sampling_time: float) -> 'DiscreteModel':
        """Return the matrices A (eq. 8), B (eq. 9) and C (eq. 10)."""
        t = float(sampling_time)
        a = np.block([[I3, t * I3], [Z3, I3]])
        b = np.vstack([0.5 * t * t * I3, t * I3])
        c = np.hstack([I3, Z3])
        return cls(t, a, b, c)

    def step(self, x: np.ndarray, u: np.ndarray, f: np.ndarray) -> np.ndarray:
        """x_{k+1} = A x_k + B u_k + f_k (eq. 6)."""
        return matvec_last(self.A, x) + matvec_last(self.B, u) + f


@dataclass(frozen=True)
class DisturbanceBounds:
    """Bounds of d_k = sigma^T f_k (eqs. 13-18), in m (per sample)."""

    d_min: np.ndarray
    d_max: np.ndarray
    d_0: np.ndarray
    delta_d: np.ndarray

    @classmethod
    def from_forces(cls, force_min: np.ndarray, force_max: np.ndarray, mass: float,
                    model: DiscreteModel) -> 'DisturbanceBounds':
        """d_min, d_max (eqs. 15-16) from F^d_min, F^d_max (N) and m (kg); d_0, delta_d (17-18)."""
        gain = SIGMA.T @ model.B / mass
        d_min = gain @ np.asarray(force_min, dtype=float)
        d_max = gain @ np.asarray(force_max, dtype=float)
        return cls(d_min, d_max, 0.5 * (d_max + d_min), 0.5 * (d_max - d_min))


def reference_state(waypoint: np.ndarray) -> np.ndarray:
    """x_bar = [w_j^T 0 0 0]^T (below eq. 12)."""
    waypoint = np.asarray(waypoint, dtype=float)
    return np.concatenate([waypoint, np.zeros_like(waypoint)], axis=-1)


def sliding_variable(x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
    """s_k = sigma^T (x_k - x_bar_k) (eq. 12), m."""
    return matvec_last(SIGMA.T, np.asarray(x, dtype=float) - x_ref)


def reaching_reference(k: int | np.ndarray, k_start: int | np.ndarray, s_0: np.ndarray,
                       convergence_steps: np.ndarray) -> np.ndarray:
    """
    s_bar_k of eq. 21: linear from s_0 at k = k_start to 0 at k = k_start + tau, then 0.

    ``k`` and ``k_start`` are ticks, or arrays of the batch shape of ``s_0`` (..., 3).
    """
    tau = np.asarray(convergence_steps, dtype=float)
    remaining = tau + np.asarray(k_start)[..., None] - np.asarray(k)[..., None]
    return np.where(remaining > 0.0, remaining / tau * s_0, 0.0)


def control_input(model: DiscreteModel, x: np.ndarray, x_ref_next: np.ndarray,
                  s_bar_next: np.ndarray, d_0: np.ndarray) -> np.ndarray:
    """u_k = (sigma^T B)^-1 [s_bar_{k+1} - sigma^T A x_k + sigma^T x_bar_{k+1} - d_0] (eq. 23)."""
    rhs = (s_bar_next - matvec_last(SIGMA.T @ model.A, x) + matvec_last(SIGMA.T, x_ref_next)
           - d_0)
    # a stack of right-hand sides (..., 3, 1): LAPACK solves each as it solves a single one
    return np.linalg.solve(SIGMA.T @ model.B, rhs[..., None])[..., 0]


def force_command(u: np.ndarray, mass: float, gravity: float) -> np.ndarray:
    """F_bar = m (u_k - g_G) with g_G = [0, 0, -g] (eq. 5), N; u (3,) or (..., 3)."""
    return mass * (np.asarray(u, dtype=float) + np.array([0.0, 0.0, gravity]))


class Condition22(str, Enum):
    """Outcome of condition (22), tau^i < |s_0^i| / (2 delta_d^i), for one axis of a segment."""

    SATISFIED = 'satisfied'
    VIOLATED = 'violated'
    NOT_APPLICABLE = 'not applicable'


def check_condition_22(s_0: np.ndarray, convergence_steps: np.ndarray,
                       delta_d: np.ndarray) -> tuple[Condition22, ...]:
    """Condition (22) per axis; ``s_0^i = 0`` gives NOT_APPLICABLE, ``delta_d^i = 0`` holds."""
    verdicts = []
    for s0, tau, delta in zip(np.abs(s_0), convergence_steps, delta_d):
        if s0 == 0.0:
            verdicts.append(Condition22.NOT_APPLICABLE)
        elif delta == 0.0 or tau < s0 / (2.0 * delta):
            verdicts.append(Condition22.SATISFIED)
        else:
            verdicts.append(Condition22.VIOLATED)
    return tuple(verdicts)
