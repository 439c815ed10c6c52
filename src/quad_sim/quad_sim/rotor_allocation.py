"""Rotor allocation of the "plus" quadrotor of Table 1: rotor speeds <-> (thrust, body torque).

Body frame x forward, y left, z up; every rotor sits at distance ``l`` (``arm_length``) from
the centre of mass and pushes along body +z with ``f_i = k_f w_i^2`` (N, ``w_i`` in rad/s):

- rotor 1 on +x, rotor 2 on +y, rotor 3 on -x, rotor 4 on -y;
- thrust ``T = f1 + f2 + f3 + f4`` (N);
- roll ``tau_x = l (f2 - f4)`` and pitch ``tau_y = l (f3 - f1)`` (N m: ``r_i x f_i``);
- yaw ``tau_z = k_t (w2^2 + w4^2 - w1^2 - w3^2)`` (N m). Each rotor's drag moment pushes the
  body against the rotor's spin, so rotors 1 and 3 spin counter-clockwise seen from above
  (spin vector +z, body moment -z) and rotors 2 and 4 clockwise (spin -z, moment +z).
"""

from __future__ import annotations

import numpy as np

from quad_sim.plant_params import PlantConfig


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
        self._inverse = inverse
        self._max_squared_speed = config.max_rotor_speed ** 2

    def rotor_speeds(self, thrust: float, torque: np.ndarray) -> np.ndarray:
        """Rotor speeds (rad/s, 4) that produce ``thrust`` (N) and body ``torque`` (N m, 3).

        Squared speeds outside ``[0, w_max^2]`` are clipped there, so an unreachable request
        gets the nearest corner of the rotor envelope rather than its exact wrench.
        """
        torque = np.asarray(torque, dtype=float)
        if torque.shape != (3,) or not np.isfinite(torque).all() or not np.isfinite(thrust):
            raise ValueError(f'expected a finite thrust and a finite torque of shape (3,), '
                             f'got {thrust!r} and {torque!r}')
        wrench = np.array([thrust, torque[0], torque[1], torque[2]])
        squared = np.clip(self._inverse @ wrench, 0.0, self._max_squared_speed)
        return np.sqrt(squared)

    def wrench(self, rotor_speeds: np.ndarray) -> tuple[float, np.ndarray]:
        """Thrust (N, along body z) and body torque (N m, 3) of ``rotor_speeds`` (rad/s, 4)."""
        speeds = np.asarray(rotor_speeds, dtype=float)
        if speeds.shape != (4,):
            raise ValueError(f'expected 4 rotor speeds, got {rotor_speeds!r}')
        result = self.matrix @ (speeds * speeds)
        return float(result[0]), result[1:]
