"""Rotor allocation of the "plus" layout: known answers, exact round trips, clipping."""

import numpy as np
import pytest
from quad_sim.rotor_allocation import RotorAllocation, wrench_parts


@pytest.fixture
def allocation(paper_config) -> RotorAllocation:
    return RotorAllocation(paper_config)


def test_hover_needs_four_equal_speeds_of_sqrt_mg_over_4kf(allocation, paper_config):
    c = paper_config
    speeds = allocation.rotor_speeds(c.mass * c.gravity, np.zeros(3))
    expected = np.sqrt(c.mass * c.gravity / (4.0 * c.thrust_coefficient))
    # inv(M) and a sqrt: a few ulps of the ~280 rad/s answer
    np.testing.assert_allclose(speeds, np.full(4, expected), rtol=1e-14)
    assert abs(expected - 280.0) < 0.1  # 279.92 rad/s for Table 1 (m = 1 kg, k_f = 3.13e-5)


def test_wrench_of_given_speeds_matches_hand_computation(allocation):
    # f_i = k_f w_i^2 with w = 100, 200, 300, 400 rad/s; l = 0.2 m; k_t = 7.5e-7 N m s^2
    thrust, torque = allocation.wrench(np.array([100.0, 200.0, 300.0, 400.0]))
    kf, l, kt = 3.13e-5, 0.2, 7.5e-7
    # products of the Table 1 constants: a few ulps
    np.testing.assert_allclose(thrust, kf * 3.0e5, rtol=1e-14)
    np.testing.assert_allclose(torque, [l * kf * (4e4 - 16e4),        # l (f2 - f4)
                                        l * kf * (9e4 - 1e4),         # l (f3 - f1)
                                        kt * (4e4 + 16e4 - 1e4 - 9e4)],  # k_t (2 + 4 - 1 - 3)
                               rtol=1e-14)


@pytest.mark.parametrize('thrust, torque', [
    (9.81, [0.0, 0.0, 0.0]),
    (9.81, [0.5, -0.5, 0.05]),
    (12.0, [0.1, -0.05, 0.01]),
    (5.0, [-0.2, 0.3, -0.02]),
    (20.0, [0.0, 0.0, 0.05]),
    (1.0, [0.01, 0.02, -0.001]),
])
def test_unclipped_wrench_round_trips(allocation, paper_config, thrust, torque):
    speeds = allocation.rotor_speeds(thrust, np.array(torque))
    assert (speeds > 0.0).all() and (speeds < paper_config.max_rotor_speed).all()
    got_thrust, got_torque = allocation.wrench(speeds)
    # inverse then forward map in float64: ~1e-15 relative; 1e-12 relative to the wrench's
    # scale (thrust times arm) for the components that are exactly 0
    np.testing.assert_allclose(got_thrust, thrust, rtol=1e-12)
    np.testing.assert_allclose(got_torque, torque, rtol=1e-12, atol=1e-12 * thrust * 0.2)


def test_negative_thrust_clips_every_rotor_to_zero(allocation):
    np.testing.assert_array_equal(allocation.rotor_speeds(-1.0, np.zeros(3)), np.zeros(4))


def test_excessive_thrust_clips_every_rotor_to_max_speed(allocation, paper_config):
    speeds = allocation.rotor_speeds(1000.0, np.zeros(3))
    np.testing.assert_array_equal(speeds, np.full(4, paper_config.max_rotor_speed))


def test_excessive_roll_torque_stops_rotor_4_and_keeps_the_others_in_range(allocation):
    # at hover, tau_x = 1 N m needs w4^2 = 78355 - 1 / (2 l k_f) = -1517 < 0: clipped to 0
    speeds = allocation.rotor_speeds(9.81, np.array([1.0, 0.0, 0.0]))
    assert speeds[3] == 0.0
    assert (speeds[:3] > 0.0).all()
    assert speeds[1] > speeds[0] == pytest.approx(speeds[2], rel=1e-12)


@pytest.mark.parametrize('torque', [[0.0, 0.0], [0.0, np.nan, 0.0]])
def test_bad_torque_raises(allocation, torque):
    with pytest.raises(ValueError):
        allocation.rotor_speeds(9.81, np.array(torque))


@pytest.mark.parametrize('thrust, torque', [
    (9.81, np.zeros(4)),                     # four torque components
    (np.full(2, 9.81), np.zeros(3)),         # a batch of thrusts with one torque
    (9.81, np.zeros((2, 3))),                # one thrust with a batch of torques
])
def test_mismatched_shapes_raise(allocation, thrust, torque):
    with pytest.raises(ValueError, match='expected a finite thrust'):
        allocation.rotor_speeds(thrust, torque)


@pytest.mark.parametrize('count', [3, 5])
def test_other_than_four_rotor_speeds_raise(allocation, count):
    with pytest.raises(ValueError, match='expected 4 rotor speeds'):
        allocation.wrench(np.full(count, 100.0))


def test_single_wrench_thrust_is_a_float_and_the_matrix_is_read_only(allocation):
    thrust, torque = allocation.wrench(np.full(4, 100.0))
    assert isinstance(thrust, float) and torque.shape == (3,)
    with pytest.raises(ValueError, match='read-only'):
        allocation.matrix[0, 0] = 1.0


def test_wrench_parts_by_hand():
    # Rows [1, 0, 2, 0], [0, -1, 0, 3] and an all-zero row times the squares (3, 4, 5, 6):
    # 1*3 + 2*5 = 13, -4 + 3*6 = 14, and 0 (zero terms left out, the zero row 0 of the
    # squares' type); with a first square of 0 the zero row is still 0.
    rows = ((1.0, 0.0, 2.0, 0.0), (0.0, -1.0, 0.0, 3.0), (0.0, 0.0, 0.0, 0.0))
    assert wrench_parts(rows, (3.0, 4.0, 5.0, 6.0)) == (13.0, 14.0, 0.0)
    assert wrench_parts(rows, (0.0, 4.0, 5.0, 6.0)) == (10.0, 14.0, 0.0)
    batch = wrench_parts(rows, tuple(np.array([v, 2.0 * v]) for v in (3.0, 4.0, 5.0, 6.0)))
    np.testing.assert_array_equal(np.array(batch), [[13.0, 26.0], [14.0, 28.0], [0.0, 0.0]])
