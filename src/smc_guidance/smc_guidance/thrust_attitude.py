"""
From the force command F_bar to the inner loop's setpoints (Section 3.5), with optional limits.

The inner attitude loop needs a thrust magnitude |F_bar| (N) and an attitude whose body z
axis points along F_bar / |F_bar|, with the heading set by a yaw reference (rad). The
optional limits (per-axis |u_i| bounds, a maximum tilt, a thrust range) are off unless
configured; :class:`LimitFlags` says which of them acted on a command.

:func:`limit_command` and :func:`thrust_and_attitude` take one command (u (3,), F_bar (3,))
or a batch (N, 3), with each row computed by the float operations of a single call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quad_common.rotations import matrix_to_quat
from quad_common.vectors import norm_last

_TINY = 1e-12  # N; below this |F_bar| has no direction worth following


@dataclass(frozen=True)
class LimitFlags:
    """Which limit changed the command (the visible trace of Fig. 8's bounds)."""

    control_input: bool = False
    tilt: bool = False
    thrust: bool = False

    @property
    def any_active(self) -> bool:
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
        """
        Limit u, then the tilt and magnitude of F_bar = m (u - g_G) (eq. 5).

        Returns the applied control input (m/s^2, consistent with the applied force), the
        applied force F_bar (N), and the flags of the limits that acted.
        """
        u_applied, force, flags = limit_command(self, u, mass, gravity)
        return u_applied, force, LimitFlags(*(bool(f) for f in flags))


def limit_command(limits: CommandLimits, u: np.ndarray, mass: float, gravity: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    :meth:`CommandLimits.apply` on u (3,) or a batch (..., 3).

    Returns (u_applied, F_bar, flags) with flags (..., 3) bool: [u bound, tilt, thrust range].
    """
    u = np.asarray(u, dtype=float)
    up = np.array([0.0, 0.0, gravity])
    bound = np.where(limits.control_input_limit > 0.0, limits.control_input_limit, np.inf)
    u_limited = np.clip(u, -bound, bound)
    u_flag = np.any(u_limited != u, axis=-1)
    force = mass * (u_limited + up)
    tilt_flag = np.zeros(u.shape[:-1], dtype=bool)
    if limits.max_tilt > 0.0:
        horizontal = np.hypot(force[..., 0], force[..., 1])
        vertical = np.maximum(force[..., 2], 0.0)
        allowed = vertical * np.tan(limits.max_tilt)
        tilt_flag = horizontal > allowed
        if tilt_flag.any():
            scale = allowed / np.where(tilt_flag, horizontal, 1.0)
            tilted = np.stack([force[..., 0] * scale, force[..., 1] * scale, vertical], axis=-1)
            force = np.where(tilt_flag[..., None], tilted, force)
    magnitude = norm_last(force)
    upper = limits.thrust_max if limits.thrust_max > 0.0 else np.inf
    thrust_flag = (magnitude < limits.thrust_min) | (magnitude > upper)
    if thrust_flag.any():
        target = np.minimum(np.maximum(magnitude, limits.thrust_min), upper)
        has_direction = magnitude > _TINY
        direction = np.where(has_direction[..., None],
                             force / np.where(has_direction, magnitude, 1.0)[..., None],
                             np.array([0.0, 0.0, 1.0]))
        force = np.where(thrust_flag[..., None], target[..., None] * direction, force)
    u_applied = force / mass - up
    return u_applied, force, np.stack([u_flag, tilt_flag, thrust_flag], axis=-1)


def thrust_and_attitude(force: np.ndarray, yaw: float) -> tuple[float, np.ndarray]:
    """
    Thrust magnitude |F_bar| (N) and attitude quaternion [x, y, z, w] (body to world).

    The body z axis is F_bar / |F_bar|; the body x axis is the heading ``yaw`` (rad)
    projected onto the plane normal to it. A zero force keeps the body z axis vertical.
    A batch of forces (N, 3) gives thrusts (N,) and quaternions (N, 4).
    """
    force = np.asarray(force, dtype=float)
    thrust = norm_last(force)
    has_direction = thrust > _TINY
    z_b = np.where(has_direction[..., None],
                   force / np.where(has_direction, thrust, 1.0)[..., None],
                   np.array([0.0, 0.0, 1.0]))
    heading = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    y_b = np.cross(z_b, heading)
    y_norm = norm_last(y_b)
    along = y_norm < 1e-9  # thrust along the heading: use the lateral direction
    y_b = y_b / np.where(along, 1.0, y_norm)[..., None]
    x_b = np.cross(y_b, z_b)
    if along.any():
        lateral = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
        x_lat = np.cross(lateral, z_b)
        with np.errstate(invalid='ignore', divide='ignore'):  # rows not along: unused
            x_lat = x_lat / norm_last(x_lat)[..., None]
        y_lat = np.cross(z_b, x_lat)
        x_b = np.where(along[..., None], x_lat, x_b)
        y_b = np.where(along[..., None], y_lat, y_b)
    attitude = matrix_to_quat(np.stack([x_b, y_b, z_b], axis=-1))
    return (float(thrust) if thrust.ndim == 0 else thrust), attitude
