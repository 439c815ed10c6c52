"""
Unit-quaternion and rotation-matrix helpers shared by the plant and the controllers.

Convention, everywhere in this project: a quaternion is a numpy array ``[x, y, z, w]``
(the field order of ``geometry_msgs/Quaternion``), Hamilton product, and ``q`` rotates
body-frame vectors into the world frame: ``v_world = R(q) @ v_body``. ``R(q)`` is the
transpose of the paper's attitude matrix ``D`` (eq. 2 writes ``F_G = D^T F_B``), so
``R(q) = D^T``.

Frames: world ``S_G`` is ENU with z up; body ``S_B`` is x forward, y left, z up.

Every function takes one quaternion (shape ``(4,)``, a vector ``(3,)``, a matrix ``(3, 3)``)
or a batch with leading axes (``(N, 4)``, ...) and computes each element of a batch with the
float operations of the single call (:mod:`quad_common.vectors`), so a batched mission and
the single mission of the same inputs agree bit for bit.
"""

from __future__ import annotations

import numpy as np
from quad_common.vectors import split_last, stack_last

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def quat_product_parts(p: tuple, q: tuple) -> tuple:
    """
    Components of the Hamilton product ``p * q`` from the components of ``p`` and ``q``.

    Each component is a float or an array (same shapes): the formula of :func:`quat_multiply`.
    When ``q``'s scalar part is the float 0.0 (a pure quaternion, as in the kinematics
    ``q_dot = 0.5 q * [w, 0]``) the terms it multiplies are left out: they add exact zeros.
    """
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    if isinstance(qw, float) and qw == 0.0:
        return (pw * qx + py * qz - pz * qy,
                pw * qy - px * qz + pz * qx,
                pw * qz + px * qy - py * qx,
                -(px * qx) - py * qy - pz * qz)
    return (pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz)


def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p * q`` of two ``[x, y, z, w]`` quaternions (or batches, (..., 4))."""
    return stack_last(quat_product_parts(split_last(p), split_last(q)))


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse, for a unit quaternion)."""
    return np.asarray(q, dtype=float) * np.array([-1.0, -1.0, -1.0, 1.0])


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """
    Scale ``q`` to unit norm; raises ``ValueError`` on a zero or non-finite quaternion.

    The norm is ``sqrt(((x^2 + y^2) + z^2) + w^2)``, per quaternion of a batch (..., 4).
    """
    x, y, z, w = split_last(q)
    norm = np.sqrt(((x * x + y * y) + z * z) + w * w)
    if not (np.isfinite(norm) & (norm != 0.0)).all():
        raise ValueError(f"quaternion {q!r} cannot be normalised")
    return np.asarray(q, dtype=float) / norm[..., None]


def body_z_axis_parts(x, y, z, w) -> tuple:
    """Third column of ``R(q)``, the body z axis in the world frame, from ``q``'s components."""
    return (2.0 * (x * z + y * w), 2.0 * (y * z - x * w), 1.0 - 2.0 * (x * x + y * y))


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """
    Rotation matrix ``R`` (body to world) of the unit quaternion ``q`` (``R = D^T``).

    A batch (..., 4) gives (..., 3, 3).
    """
    x, y, z, w = split_last(q)
    r02, r12, r22 = body_z_axis_parts(x, y, z, w)
    rows = [[1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), r02],
            [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), r12],
            [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), r22]]
    return np.moveaxis(np.array(rows, dtype=float), (0, 1), (-2, -1))


def matrix_to_quat(rot: np.ndarray) -> np.ndarray:
    """
    Return unit quaternion ``[x, y, z, w]``, ``w >= 0``, of a rotation matrix (Shepperd's method).

    A batch (..., 3, 3) gives (..., 4); each matrix takes the branch a single call takes.
    """
    m = np.asarray(rot, dtype=float)
    flat = m.reshape(-1, 3, 3)
    m00, m11, m22 = flat[:, 0, 0], flat[:, 1, 1], flat[:, 2, 2]
    trace = m00 + m11 + m22
    first = trace > 0.0
    second = ~first & (m00 > m11) & (m00 > m22)
    third = ~first & ~second & (m11 > m22)
    fourth = ~(first | second | third)
    q = np.empty((flat.shape[0], 4))
    for branch, rows in enumerate((first, second, third, fourth)):
        if rows.any():
            q[rows] = _shepperd_branch(branch, flat[rows])
    x, y, z, w = split_last(q)
    q = q / np.sqrt(((x * x + y * y) + z * z) + w * w)[:, None]
    q = np.where(q[:, 3:] < 0.0, -q, q)
    return q.reshape(m.shape[:-2] + (4,))


def _shepperd_branch(branch: int, m: np.ndarray) -> np.ndarray:
    """Shepperd's formula for the matrices ``m`` (n, 3, 3) that take ``branch`` (0 to 3)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = (
        (m[:, i, 0], m[:, i, 1], m[:, i, 2]) for i in range(3))
    if branch == 0:
        s = 2.0 * np.sqrt(1.0 + (m00 + m11 + m22))
        parts = ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s)
    elif branch == 1:
        s = 2.0 * np.sqrt(1.0 + m00 - m11 - m22)
        parts = (0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    elif branch == 2:
        s = 2.0 * np.sqrt(1.0 + m11 - m00 - m22)
        parts = ((m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s)
    else:
        s = 2.0 * np.sqrt(1.0 + m22 - m00 - m11)
        parts = ((m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s)
    return np.stack(parts, axis=-1)


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate the body-frame vector ``v`` into the world frame by the unit quaternion ``q``."""
    r = quat_to_matrix(q)
    x, y, z = split_last(np.asarray(v, dtype=float))
    return stack_last([(r[..., i, 0] * x + r[..., i, 1] * y) + r[..., i, 2] * z
                       for i in range(3)])


def yaw_quaternion(yaw: float | np.ndarray) -> np.ndarray:
    """Quaternion of a rotation by ``yaw`` (rad) about the world z axis (batch: (..., 4))."""
    half = 0.5 * np.asarray(yaw, dtype=float)
    zero = np.zeros_like(half)
    return stack_last([zero, zero, np.sin(half), np.cos(half)])
