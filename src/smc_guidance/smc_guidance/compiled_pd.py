"""
The saturated attitude PD of Section 4.1 on scalars, compiled by numba: one law for all paths.

:func:`pd_torque` is :meth:`smc_guidance.attitude_pd.AttitudePD.torque` of one attitude
written on scalars in the float operations of the batched numpy form (the quaternion error
q_e = q^-1 * q_d as :func:`quad_common.rotations.quat_product_parts` expands it,
e = 2 sign(w_e) vec(q_e), then sat(K_p e - K_d omega) per body axis), so that the node's PD,
the offline runner and the compiled batch kernel (:mod:`mission_runner.flight_kernel`,
which calls it from compiled code) fly the same machine code. ``cache=True``: compiled once
per machine, then loaded from numba's cache.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def pd_torque(q, rates, setpoint, kp, kd, limits, out):
    """
    Store in ``out`` (3) the body torque (N m) of the attitude PD (Section 4.1).

    From the attitude ``q`` and ``setpoint`` ([x, y, z, w]), the body rates (rad/s, 3), the
    gains K_p (N m/rad) and K_d (N m s/rad) and the per-axis saturation ``limits`` (N m, 3).
    """
    px, py, pz, pw = -q[0], -q[1], -q[2], q[3]
    qx, qy, qz, qw = setpoint[0], setpoint[1], setpoint[2], setpoint[3]
    ex = pw * qx + px * qw + py * qz - pz * qy
    ey = pw * qy - px * qz + py * qw + pz * qx
    ez = pw * qz + px * qy - py * qx + pz * qw
    ew = pw * qw - px * qx - py * qy - pz * qz
    sign = 2.0 if ew >= 0.0 else -2.0
    errors = (ex, ey, ez)
    for i in range(3):
        raw = kp * (sign * errors[i]) - kd * rates[i]
        out[i] = min(max(raw, -limits[i]), limits[i])
