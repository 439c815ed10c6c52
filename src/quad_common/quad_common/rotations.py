"""Unit-quaternion and rotation-matrix helpers shared by the plant and the controllers.

Convention, everywhere in this project: a quaternion is a numpy array ``[x, y, z, w]``
(the field order of ``geometry_msgs/Quaternion``), Hamilton product, and ``q`` rotates
body-frame vectors into the world frame: ``v_world = R(q) @ v_body``. ``R(q)`` is the
transpose of the paper's attitude matrix ``D`` (eq. 2 writes ``F_G = D^T F_B``), so
``R(q) = D^T``.

Frames: world ``S_G`` is ENU with z up; body ``S_B`` is x forward, y left, z up.
"""

from __future__ import annotations

import numpy as np

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p * q`` of two ``[x, y, z, w]`` quaternions."""
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return np.array([
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
        pw * qw - px * qx - py * qy - pz * qz,
    ])


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse, for a unit quaternion)."""
    return np.array([-q[0], -q[1], -q[2], q[3]])


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Scale ``q`` to unit norm; raises ``ValueError`` on a zero or non-finite quaternion."""
    norm = float(np.linalg.norm(q))
    if not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f"quaternion {q!r} cannot be normalised")
    return np.asarray(q, dtype=float) / norm


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix ``R`` (body to world) of the unit quaternion ``q`` (``R = D^T``)."""
    x, y, z, w = q
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
    ])


def matrix_to_quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[x, y, z, w]``, ``w >= 0``, of a rotation matrix (Shepperd's method)."""
    m = np.asarray(rot, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * np.sqrt(1.0 + trace)
        q = np.array([(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s,
                      (m[1, 0] - m[0, 1]) / s, 0.25 * s])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([0.25 * s, (m[0, 1] + m[1, 0]) / s,
                      (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s])
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 1] + m[1, 0]) / s, 0.25 * s,
                      (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s,
                      0.25 * s, (m[1, 0] - m[0, 1]) / s])
    q = q / np.linalg.norm(q)
    return -q if q[3] < 0.0 else q


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate the body-frame vector ``v`` into the world frame by the unit quaternion ``q``."""
    return quat_to_matrix(q) @ np.asarray(v, dtype=float)


def yaw_quaternion(yaw: float) -> np.ndarray:
    """Quaternion of a rotation by ``yaw`` (rad) about the world z axis."""
    return np.array([0.0, 0.0, np.sin(0.5 * yaw), np.cos(0.5 * yaw)])
