"""One vector and a batch of them give the same bits: the last-axis helpers and rotations."""

import numpy as np
import pytest
from quad_common.rotations import (
    matrix_to_quat, quat_conjugate, quat_multiply, quat_normalize, quat_to_matrix, rotate,
    yaw_quaternion)
from quad_common.vectors import dot_last, matvec_last, norm_last, split_last, stack_last

RNG = np.random.default_rng(11)
BATCH = RNG.normal(size=(64, 4))
UNIT = BATCH / np.linalg.norm(BATCH, axis=1)[:, None]


def rows_of(function, *batches):
    return np.array([function(*row) for row in zip(*batches)])


def test_split_and_stack_round_trip_for_one_vector_and_a_batch():
    v = np.array([1.0, -2.0, 3.5])
    assert split_last(v) == (1.0, -2.0, 3.5) and all(type(x) is float for x in split_last(v))
    np.testing.assert_array_equal(stack_last(split_last(v)), v)
    np.testing.assert_array_equal(stack_last(split_last(BATCH)), BATCH)
    three = RNG.normal(size=(2, 5, 4))
    np.testing.assert_array_equal(stack_last(split_last(three)), three)
    np.testing.assert_array_equal(stack_last([np.arange(3.0), 1.0]), [[0, 1], [1, 1], [2, 1]])


def test_sums_of_a_batch_are_the_sums_of_its_rows_bit_for_bit():
    matrix = RNG.normal(size=(3, 4))
    np.testing.assert_array_equal(norm_last(BATCH), rows_of(norm_last, BATCH))
    np.testing.assert_array_equal(dot_last(BATCH, UNIT), rows_of(dot_last, BATCH, UNIT))
    np.testing.assert_array_equal(matvec_last(matrix, BATCH),
                                  rows_of(lambda v: matvec_last(matrix, v), BATCH))
    # and they are the plain sums, in index order
    v = BATCH[0]
    assert norm_last(v) == np.sqrt(((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2]) + v[3] * v[3])
    np.testing.assert_allclose(matvec_last(matrix, BATCH), BATCH @ matrix.T, rtol=1e-14)


def test_rotations_of_a_batch_are_the_rotations_of_its_rows():
    np.testing.assert_array_equal(quat_multiply(UNIT, BATCH), rows_of(quat_multiply, UNIT, BATCH))
    np.testing.assert_array_equal(quat_conjugate(UNIT), rows_of(quat_conjugate, UNIT))
    np.testing.assert_array_equal(quat_normalize(BATCH), rows_of(quat_normalize, BATCH))
    np.testing.assert_array_equal(quat_to_matrix(UNIT), rows_of(quat_to_matrix, UNIT))
    vectors = RNG.normal(size=(64, 3))
    np.testing.assert_array_equal(rotate(UNIT, vectors), rows_of(rotate, UNIT, vectors))
    yaws = RNG.uniform(-3.0, 3.0, 8)
    np.testing.assert_array_equal(yaw_quaternion(yaws), rows_of(yaw_quaternion, yaws))


def test_matrix_to_quat_takes_each_shepperd_branch_per_row():
    # trace > 0; then the largest diagonal element on x, y, z (half turns about each axis)
    half_turns = [np.array([0.0, 0.0, 0.0, 1.0]), np.array([1.0, 0.1, 0.0, 0.05]),
                  np.array([0.1, 1.0, 0.0, 0.05]), np.array([0.0, 0.1, 1.0, 0.05])]
    q = np.array([v / np.linalg.norm(v) for v in half_turns] + list(UNIT))
    matrices = quat_to_matrix(q)
    back = matrix_to_quat(matrices)
    np.testing.assert_array_equal(back, rows_of(matrix_to_quat, matrices))
    np.testing.assert_allclose(back, q * np.sign(q[:, 3:]), atol=1e-12)


def test_normalize_refuses_a_batch_with_a_zero_row():
    bad = BATCH.copy()
    bad[7] = 0.0
    with pytest.raises(ValueError):
        quat_normalize(bad)
