"""Quaternion helpers against hand-derived rotations."""

import numpy as np
import pytest
from quad_common.rotations import (
    matrix_to_quat, quat_conjugate, quat_multiply, quat_normalize, quat_to_matrix, rotate,
    yaw_quaternion)


def about(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.concatenate([np.sin(angle / 2) * axis, [np.cos(angle / 2)]])


def test_quarter_turn_about_z_maps_x_to_y():
    np.testing.assert_allclose(rotate(about([0, 0, 1], np.pi / 2), [1, 0, 0]), [0, 1, 0],
                               atol=1e-15)
    np.testing.assert_allclose(rotate(yaw_quaternion(np.pi / 2), [1, 0, 0]), [0, 1, 0],
                               atol=1e-15)


def test_quarter_turn_about_x_maps_y_to_z():
    np.testing.assert_allclose(rotate(about([1, 0, 0], np.pi / 2), [0, 1, 0]), [0, 0, 1],
                               atol=1e-15)


def test_product_composes_rotations():
    p, q = about([1, 2, 3], 0.7), about([-1, 0.5, 2], 1.9)
    np.testing.assert_allclose(quat_to_matrix(quat_multiply(p, q)),
                               quat_to_matrix(p) @ quat_to_matrix(q), atol=1e-15)
    np.testing.assert_allclose(quat_multiply(p, quat_conjugate(p)), [0, 0, 0, 1], atol=1e-15)


@pytest.mark.parametrize('axis, angle', [([1, 0, 0], 3.1), ([0, 1, 0], 2.9), ([0, 0, 1], -3.0),
                                         ([1, 1, 1], 0.2), ([1, -2, 0.3], 3.14159)])
def test_matrix_round_trip(axis, angle):
    q = about(axis, angle)
    back = matrix_to_quat(quat_to_matrix(q))
    assert back[3] >= 0.0
    np.testing.assert_allclose(back, q if q[3] >= 0 else -q, atol=1e-12)


def test_normalize_refuses_zero():
    with pytest.raises(ValueError):
        quat_normalize(np.zeros(4))
    np.testing.assert_allclose(quat_normalize(np.array([0, 0, 0, 2.0])), [0, 0, 0, 1])
