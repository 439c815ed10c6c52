"""
Rotor allocation of the "plus" quadrotor of Table 1: rotor speeds <-> (thrust, body torque).

Body frame x forward, y left, z up; every rotor sits at distance ``l`` (``arm_length``) from
the centre of mass and pushes along body +z with ``f_i = k_f w_i^2`` (N, ``w_i`` in rad/s):

- rotor 1 on +x, rotor 2 on +y, rotor 3 on -x, rotor 4 on -y;
- thrust ``T = f1 + f2 + f3 + f4`` (N);
- roll ``tau_x = l (f2 - f4)`` and pitch ``tau_y = l (f3 - f1)`` (N m: ``r_i x f_i``);
- yaw ``tau_z = k_t (w2^2 + w4^2 - w1^2 - w3^2)`` (N m). Each rotor's drag moment pushes the
  body against the rotor's spin, so rotors 1 and 3 spin counter-clockwise seen from above
  (spin vector +z, body moment -z) and rotors 2 and 4 clockwise (spin -z, moment +z).

Both maps take one wrench or rotor set, or a batch with leading axes ((N,) thrusts,
(N, 3) torques, (N, 4) speeds), with the products written out element-wise
(:mod:`quad_common.vectors`): row i of a batch equals the single call on row i, bit for bit.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from quad_common.vectors import matvec_last, split_last, stack_last
from quad_sim.plant_params import PlantConfig


def wrench_parts(rows: Sequence[Sequence[float]], squares: Sequence) -> tuple:
    """
    ``M w^2`` by rows: ``((m_r1 a + m_r2 b) + m_r3 c) + m_r4 d``, ``squares = (a, b, c, d)``.

    ``rows`` are rows of ``M`` (floats); each square a float or an array (a batch). Terms of
    zero coefficients are left out: adding the exact zero they give changes no sum.
    """
    out = []
    for row in rows:
        total = None
        for coefficient, square in zip(row, squares):
            if coefficient != 0.0:
                term = coefficient * square
                total = term if total is None else total + term
        out.append(0.0 * squares[0] if total is None else total)
    return tuple(out)


class RotorAllocation:
    """The 4x4 map ``[T, tau_x, tau_y, tau_z] = M [w1^2, w2^2, w3^2, w4^2]`` and its inverse."""

    def __init__(self, config: PlantConfig) -> None:
        kf = config.thrust_coefficient
        lkf = config.arm_length * kf
        kt = config.moment_coefficient
        matrix = np.array([
            [kf, kf, kf, kf],
            [0.0, lkf, 0.0, -lkf],
            [-lkf, 0.0, lkf, 0.0],
            [-kt, kt, -kt, kt],
        ])
        inverse = np.linalg.inv(matrix)
        matrix.flags.writeable = False
        inverse.flags.writeable = False
        self.matrix = matrix  # M, read-only: w^2 (rad^2/s^2) -> [T (N), tau (N m)]
        self.rows = tuple(tuple(row) for row in matrix.tolist())  # M as rows of floats
        self._inverse = inverse
        self._max_squared_speed = config.max_rotor_speed ** 2

    def rotor_speeds(self, thrust: float, torque: np.ndarray) -> np.ndarray:
        """
        Rotor speeds (rad/s, 4) that produce ``thrust`` (N) and body ``torque`` (N m, 3).

        Squared speeds outside ``[0, w_max^2]`` are clipped there, so an unreachable request
        gets the nearest corner of the rotor envelope rather than its exact wrench. A batch:
        thrusts (N,) and torques (N, 3) give speeds (N, 4).
        """
        torque = np.asarray(torque, dtype=float)
        thrust_array = np.asarray(thrust, dtype=float)
        if (torque.shape[-1:] != (3,) or thrust_array.shape != torque.shape[:-1]
                or not np.isfinite(torque).all() or not np.isfinite(thrust_array).all()):
            raise ValueError(f'expected a finite thrust and a finite torque of shape (3,) '
                             f'(a batch: thrusts (N,) and torques (N, 3)), got {thrust!r} and '
                             f'{torque!r}')
        thrust_parts = thrust_array.tolist() if thrust_array.ndim == 0 else thrust_array
        wrench = stack_last((thrust_parts, *split_last(torque)))
        squared = np.clip(matvec_last(self._inverse, wrench), 0.0, self._max_squared_speed)
        return np.sqrt(squared)

    def wrench(self, rotor_speeds: np.ndarray) -> tuple[float, np.ndarray]:
        """
        Thrust (N, along body z) and body torque (N m, 3) of ``rotor_speeds`` (rad/s, 4).

        A batch (N, 4) gives thrusts (N,) and torques (N, 3).
        """
        speeds = np.asarray(rotor_speeds, dtype=float)
        if speeds.shape[-1:] != (4,):
            raise ValueError(f'expected 4 rotor speeds, got {rotor_speeds!r}')
        thrust, *torque = wrench_parts(self.rows, split_last(speeds * speeds))
        if speeds.ndim == 1:
            return float(thrust), np.array(torque)
        return np.asarray(thrust), stack_last(torque)
