"""From the force command F_bar to the inner loop's setpoints (Section 3.5), with optional limits.

The inner attitude loop needs a thrust magnitude |F_bar| (N) and an attitude whose body z
axis points along F_bar / |F_bar|, with the heading set by a yaw reference (rad). The
optional limits (per-axis |u_i| bounds, a maximum tilt, a thrust range) are off unless
configured; :class:`LimitFlags` says which of them acted on a command.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quad_common.rotations import matrix_to_quat

_TINY = 1e-12  # N; below this |F_bar| has no direction worth following


@dataclass(frozen=True)
class LimitFlags:
    """Which limit changed the command (the visible trace of Fig. 8's bounds)."""

    control_input: bool = False
    tilt: bool = False
    thrust: bool = False

    @property
    def any(self) -> bool:
        return self.control_input or self.tilt or self.thrust


@dataclass(frozen=True)
class CommandLimits:
    """Bounds on the command; each 0 means that bound is off."""

    control_input_limit: np.ndarray  # m/s^2 per axis, symmetric |u_i| <= limit_i
    max_tilt: float                  # rad, angle between F_bar and the world z axis
    thrust_min: float                # N
    thrust_max: float                # N

    def apply(self, u: np.ndarray, mass: float, gravity: float
              ) -> tuple[np.ndarray, np.ndarray, LimitFlags]:
        """Limit u, then the tilt and magnitude of F_bar = m (u - g_G) (eq. 5).

        Returns the applied control input (m/s^2, consistent with the applied force), the
        applied force F_bar (N), and the flags of the limits that acted.
        """
        bound = np.where(self.control_input_limit > 0.0, self.control_input_limit, np.inf)
        u_limited = np.clip(u, -bound, bound)
        u_flag = bool(np.any(u_limited != u))
        force = mass * (u_limited + np.array([0.0, 0.0, gravity]))
        tilt_flag = False
        if self.max_tilt > 0.0:
            horizontal = float(np.hypot(force[0], force[1]))
            allowed = max(force[2], 0.0) * np.tan(self.max_tilt)
            if horizontal > allowed:
                scale = allowed / horizontal
                force = np.array([force[0] * scale, force[1] * scale, max(force[2], 0.0)])
                tilt_flag = True
        magnitude = float(np.linalg.norm(force))
        thrust_flag = False
        upper = self.thrust_max if self.thrust_max > 0.0 else np.inf
        if magnitude < self.thrust_min or magnitude > upper:
            target = min(max(magnitude, self.thrust_min), upper)
            direction = force / magnitude if magnitude > _TINY else np.array([0.0, 0.0, 1.0])
            force = target * direction
            thrust_flag = True
        u_applied = force / mass - np.array([0.0, 0.0, gravity])
        return u_applied, force, LimitFlags(u_flag, tilt_flag, thrust_flag)


def thrust_and_attitude(force: np.ndarray, yaw: float) -> tuple[float, np.ndarray]:
    """Thrust magnitude |F_bar| (N) and attitude quaternion [x, y, z, w] (body to world).

    The body z axis is F_bar / |F_bar|; the body x axis is the heading ``yaw`` (rad)
    projected onto the plane normal to it. A zero force keeps the body z axis vertical.
    """
    force = np.asarray(force, dtype=float)
    thrust = float(np.linalg.norm(force))
    z_b = force / thrust if thrust > _TINY else np.array([0.0, 0.0, 1.0])
    heading = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    y_b = np.cross(z_b, heading)
    if np.linalg.norm(y_b) < 1e-9:  # thrust along the heading: use the lateral direction
        lateral = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
        x_b = np.cross(lateral, z_b)
        x_b /= np.linalg.norm(x_b)
        y_b = np.cross(z_b, x_b)
    else:
        y_b /= np.linalg.norm(y_b)
        x_b = np.cross(y_b, z_b)
    return thrust, matrix_to_quat(np.column_stack([x_b, y_b, z_b]))
