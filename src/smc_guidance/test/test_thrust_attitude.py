"""F_bar to setpoints (Section 3.5) and the optional command limits."""

import dataclasses
import warnings

import numpy as np
import pytest
from quad_common.rotations import quat_to_matrix
from smc_guidance.guidance_law import _shepperd, guidance_step_floats, SmcGuidance
from smc_guidance.guidance_params import GuidanceConfig
from smc_guidance.sliding_mode import reference_state, sliding_variable
from smc_guidance.thrust_attitude import (CommandLimits, limit_command, LimitFlags,
                                          thrust_and_attitude)

FORCES = [[0.0, 0.0, 9.81], [0.5, -0.2, 9.0], [3.0, 4.0, 1.0], [-2.0, 0.0, 0.5],
          [1.0, 0.0, 0.0], [0.0, 0.0, -4.0], [0.3, 0.3, -9.0]]


@pytest.mark.parametrize('force', FORCES)
@pytest.mark.parametrize('yaw', [0.0, 0.7, -2.5, np.pi])
def test_rotated_body_z_times_thrust_gives_force(force, yaw):
    thrust, q = thrust_and_attitude(np.array(force), yaw)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-12
    # 1e-12 N: round-off of the orthonormal frame and the matrix-to-quaternion conversion.
    np.testing.assert_allclose(thrust * quat_to_matrix(q)[:, 2], force, atol=1e-12)


@pytest.mark.parametrize('yaw', [0.0, 0.7, -2.5])
def test_heading_follows_yaw_reference(yaw):
    _, q = thrust_and_attitude(np.array([0.4, -0.3, 9.0]), yaw)
    x_body = quat_to_matrix(q)[:, 0]
    heading = np.arctan2(x_body[1], x_body[0])
    assert abs(np.angle(np.exp(1j * (heading - yaw)))) < 0.06  # tilt ~3 deg skews it slightly


def test_hover_force_gives_level_attitude():
    thrust, q = thrust_and_attitude(np.array([0.0, 0.0, 9.81]), 0.0)
    assert thrust == pytest.approx(9.81, rel=1e-15)
    np.testing.assert_allclose(q, [0.0, 0.0, 0.0, 1.0], atol=1e-15)


def test_zero_force_keeps_body_z_vertical():
    thrust, q = thrust_and_attitude(np.zeros(3), 0.3)
    assert thrust == 0.0
    np.testing.assert_allclose(quat_to_matrix(q)[:, 2], [0.0, 0.0, 1.0], atol=1e-15)


def off_limits():
    return CommandLimits(np.zeros(3), 0.0, 0.0, 0.0)


def test_limits_off_change_nothing():
    u = np.array([5.0, -7.0, 30.0])
    u_applied, force, flags = off_limits().apply(u, 1.5, 9.81)
    np.testing.assert_allclose(u_applied, u, atol=1e-14)
    np.testing.assert_allclose(force, 1.5 * (u + [0, 0, 9.81]), atol=1e-14)
    assert not flags.any_active


def test_control_input_limit_clips_each_axis():
    limits = CommandLimits(np.array([1.0, 0.0, 2.0]), 0.0, 0.0, 0.0)
    u_applied, _, flags = limits.apply(np.array([3.0, -5.0, -4.0]), 1.0, 9.81)
    np.testing.assert_allclose(u_applied, [1.0, -5.0, -2.0], atol=1e-14)
    assert flags.control_input and not flags.tilt and not flags.thrust


def test_tilt_limit_keeps_vertical_force():
    limits = CommandLimits(np.zeros(3), np.deg2rad(20.0), 0.0, 0.0)
    _, force, flags = limits.apply(np.array([9.81, 0.0, 0.0]), 1.0, 9.81)
    assert flags.tilt
    assert force[2] == pytest.approx(9.81)
    assert np.arctan2(np.hypot(force[0], force[1]), force[2]) == pytest.approx(np.deg2rad(20.0))


def test_thrust_range_scales_magnitude_only():
    limits = CommandLimits(np.zeros(3), 0.0, 2.0, 12.0)
    _, force, flags = limits.apply(np.array([6.0, 0.0, 6.0]), 1.0, 9.81)
    assert flags.thrust and np.linalg.norm(force) == pytest.approx(12.0)
    _, low, low_flags = limits.apply(np.array([0.0, 0.0, -9.81]), 1.0, 9.81)
    assert low_flags.thrust
    np.testing.assert_allclose(low, [0.0, 0.0, 2.0])


def test_guidance_reports_limited_commands():
    config = GuidanceConfig.from_params({'control_input_limit': [0.1, 0.1, 0.1]})
    command = SmcGuidance(config).update(0, np.zeros(3), np.zeros(3), np.array([3.0, 3.0, 3.0]))
    assert command.limits.control_input
    assert np.all(np.abs(command.applied_control_input) <= 0.1 + 1e-12)
    assert np.any(np.abs(command.control_input) > 0.1)


R2, R3, R6 = np.sqrt(2.0), np.sqrt(3.0), np.sqrt(6.0)


@pytest.mark.parametrize('force, yaw, frame', [
    # Tilted about x_G with the heading along x_G, which is normal to z_b: x_b is the heading,
    # y_b = z_b x x_b.
    ([0.0, 1.0, 1.0], 0.0, [[1.0, 0.0, 0.0], [0.0, 1 / R2, -1 / R2], [0.0, 1 / R2, 1 / R2]]),
    # z_b = [1, 1, 1]/sqrt 3; the heading [1, 0, 0] minus its part along z_b is [2, -1, -1]/3,
    # so x_b = [2, -1, -1]/sqrt 6 and y_b = z_b x x_b = [0, 1, -1]/sqrt 2.
    ([1.0, 1.0, 1.0], 0.0, [[2 / R6, -1 / R6, -1 / R6], [0.0, 1 / R2, -1 / R2],
                            [1 / R3, 1 / R3, 1 / R3]]),
    # Thrust along the heading (no plane to project on): x_b = lateral x z_b with lateral =
    # [-sin yaw, cos yaw, 0]; yaw 0: [0, 1, 0] x [1, 0, 0] = [0, 0, -1], a 90 deg pitch.
    ([1.0, 0.0, 0.0], 0.0, [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
    # yaw pi/2: lateral [-1, 0, 0] x [0, 1, 0] = [0, 0, -1]; y_b = z_b x x_b = [-1, 0, 0].
    ([0.0, 2.0, 0.0], np.pi / 2, [[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
])
def test_body_frame_by_hand(force, yaw, frame):
    thrust, q = thrust_and_attitude(np.array(force), yaw)
    assert thrust == pytest.approx(np.linalg.norm(force), rel=1e-15)
    # 1e-15: the frame's O(1) entries after the quaternion round trip (a few ulps)
    np.testing.assert_allclose(quat_to_matrix(q), np.array(frame).T, rtol=0, atol=1e-15)


# The single law's own Section 3.5 (guidance_step_floats) at the two degenerate forces. A u
# bound of g on z clips a falling command to u_z = -g, so F_z = m (-g + g) = 0 exactly; at
# x = w, y = w at rest with d_0 = 0 (symmetric bounds) u_x = u_y = 0 exactly (eq. 23).
# From r = [r_x, 0, 0], v = [0, 0, 10] towards w = O at k = 0: s_0 = [r_x, 0, 10],
# u_z = (59/60 10 - 1.1 10) / 0.105 = -11.1 < -g.
FALLING = np.array([0.0, 0.0, 10.0])


def test_a_zero_force_gives_the_level_attitude_at_the_yaw_reference():
    # F_bar = 0: no direction to point z_b at, so z_b stays vertical; x_b is the heading, the
    # setpoint the yaw rotation [0, 0, sin(psi/2), cos(psi/2)].
    config = GuidanceConfig.from_params({'control_input_limit': [1.0, 1.0, 9.81],
                                         'yaw_reference': 0.7})
    guidance = SmcGuidance(config)
    command = guidance.update(0, np.zeros(3), FALLING, np.zeros(3))
    assert command.thrust == 0.0 and command.limits.control_input
    np.testing.assert_array_equal(command.force, [0.0, 0.0, 0.0])
    level = [0.0, 0.0, np.sin(0.35), np.cos(0.35)]
    # 1e-15: sin, cos and the normalisation round each component (a few ulps)
    np.testing.assert_allclose(command.attitude, level, rtol=0, atol=1e-15)
    # and on floats: a zero force is none of the cases guidance_step_floats hands on
    x, x_ref = np.concatenate([np.zeros(3), FALLING]), reference_state(np.zeros(3))
    step = guidance_step_floats(guidance, 0, x, x_ref, 0, sliding_variable(x, x_ref))
    np.testing.assert_allclose(step.attitude, level, rtol=0, atol=1e-15)


def test_a_force_along_the_heading_takes_the_frame_without_projection():
    # From r_x = -1: u_x = (59/60 (-1) + 1) / 0.105 = 1 / 6.3 > 0, so F_bar = [1 / 6.3, 0, 0]
    # lies along the heading x_G (yaw 0): z_b x heading = 0, the floats hand it to the numpy
    # path, whose frame is test_body_frame_by_hand's for [1, 0, 0]: x_b = [0, 0, -1],
    # y_b = [0, 1, 0], z_b = [1, 0, 0] (a 90 deg pitch).
    config = GuidanceConfig.from_params({'control_input_limit': [0.0, 0.0, 9.81]})
    command = SmcGuidance(config).update(0, np.array([-1.0, 0.0, 0.0]), FALLING, np.zeros(3))
    # 1e-15: a handful of roundings of O(1) terms
    np.testing.assert_allclose(command.force, [1.0 / 6.3, 0.0, 0.0], rtol=1e-12, atol=1e-15)
    frame = [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]
    np.testing.assert_allclose(quat_to_matrix(command.attitude), np.array(frame).T, rtol=0,
                               atol=1e-15)


@pytest.mark.parametrize('axis', [[1.0, 1e-6, 1e-7], [1e-6, 1.0, 1e-7], [1e-7, 1e-6, 1.0],
                                  [1.0, 2.0, 3.0]],
                         ids=['x', 'y, |x| > |z|', 'z', '1 2 3'])
def test_shepperd_of_half_turns_by_hand(axis):
    # A half turn about the unit axis n is R = 2 n n^T - I, its quaternion (n, 0): trace -1,
    # so Shepperd takes the branch of the largest diagonal entry 2 n_i^2 - 1, whose component
    # comes out positive (0.25 r), and w = (R_jk - R_kj) / r = 0 keeps that sign. A near-axis
    # turn tells the branches apart: the branch of a small component, 1 + R_ii - R_jj - R_kk
    # = 4 n_i^2 = 4e-12 from O(1) entries, gets n_i with a relative error near 1e-4.
    n = np.array(axis) / np.linalg.norm(axis)
    rot = 2.0 * np.outer(n, n) - np.eye(3)
    # 1e-15: each component a few roundings of O(1) terms
    np.testing.assert_allclose(_shepperd(*rot.ravel().tolist()), [*n, 0.0], rtol=0,
                               atol=1e-15)


def test_limit_flags_default_to_no_limit_and_any_is_any_single_flag():
    assert LimitFlags() == LimitFlags(False, False, False) and not LimitFlags().any_active
    for flags in ([True, False, False], [False, True, False], [False, False, True]):
        assert LimitFlags(*flags).any_active


def test_limit_records_are_frozen():
    for record in (LimitFlags(), off_limits()):
        with pytest.raises(dataclasses.FrozenInstanceError):
            record.tilt = True


def test_control_input_limit_flags_a_clip_from_below():
    limits = CommandLimits(np.array([1.0, 0.0, 0.0]), 0.0, 0.0, 0.0)
    u_applied, _, flags = limits.apply(np.array([-3.0, 0.0, 0.0]), 1.0, 10.0)
    np.testing.assert_allclose(u_applied, [-1.0, 0.0, 0.0], atol=1e-14)
    assert flags.control_input


def test_tilt_limit_scales_the_horizontal_force_by_hand():
    # g = 10, m = 1, u = [6, 8, 0]: F_bar = [6, 8, 10] (eq. 5), 45 deg tilt. With tan(max_tilt) =
    # 0.75 the horizontal part may be 0.75 * 10 = 7.5 N of its 10 N: F = [4.5, 6, 10].
    limits = CommandLimits(np.zeros(3), np.arctan(0.75), 0.0, 0.0)
    u_applied, force, flags = limits.apply(np.array([6.0, 8.0, 0.0]), 1.0, 10.0)
    # 1e-14 N: tan(arctan(0.75)) is 0.75 to an ulp, times 10 N
    np.testing.assert_allclose(force, [4.5, 6.0, 10.0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(u_applied, [4.5, 6.0, 0.0], rtol=0, atol=1e-14)
    assert flags.tilt and not flags.control_input and not flags.thrust


@pytest.mark.parametrize('u_x', [1.0, 10.0 * np.tan(0.3)], ids=['inside', 'exactly at'])
def test_tilt_inside_or_exactly_at_the_limit_is_not_changed(u_x):
    # F_bar = [u_x, 0, 10] with g = 10, m = 1: tilt atan(u_x / 10) is 0.0997 rad, or exactly
    # max_tilt = 0.3 rad (10 tan 0.3 is the product the limit itself forms); neither exceeds it.
    limits = CommandLimits(np.zeros(3), 0.3, 0.0, 0.0)
    _, force, flags = limits.apply(np.array([u_x, 0.0, 0.0]), 1.0, 10.0)
    np.testing.assert_array_equal(force, [u_x, 0.0, 10.0])
    assert not flags.any_active


def test_tilt_limit_on_a_downward_force_leaves_no_force():
    # u = [1, 0, -12], g = 10, m = 1: F_bar = [1, 0, -2]. Rotors push only upward, so the vertical
    # part kept is max(-2, 0) = 0 N and the horizontal part allowed 0 * tan(0.3) = 0 N:
    # F_bar = 0, u_applied = F_bar / m - [0, 0, g] = [0, 0, -10].
    limits = CommandLimits(np.zeros(3), 0.3, 0.0, 0.0)
    u_applied, force, flags = limits.apply(np.array([1.0, 0.0, -12.0]), 1.0, 10.0)
    np.testing.assert_array_equal(force, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(u_applied, [0.0, 0.0, -10.0])
    assert flags.tilt


def test_thrust_limits_below_one_newton_and_the_direction_kept():
    # Hover u = 0 with g = 10: F_bar = [0, 0, 10] N, over a 0.5 N maximum: [0, 0, 0.5].
    _, force, flags = CommandLimits(np.zeros(3), 0.0, 0.0, 0.5).apply(np.zeros(3), 1.0, 10.0)
    np.testing.assert_array_equal(force, [0.0, 0.0, 0.5])
    assert flags.thrust
    # u = [6, 0, -2]: F_bar = [6, 0, 8], |F_bar| = 10 N, scaled to 5 N along itself: [3, 0, 4].
    _, force, _ = CommandLimits(np.zeros(3), 0.0, 0.0, 5.0).apply(
        np.array([6.0, 0.0, -2.0]), 1.0, 10.0)
    np.testing.assert_allclose(force, [3.0, 0.0, 4.0], rtol=0, atol=1e-15)  # 5/10 rounded once


@pytest.mark.parametrize('u_z, magnitude', [(-8.0, 2.0), (2.0, 12.0)], ids=['min', 'max'])
def test_thrust_exactly_at_a_bound_is_not_changed(u_z, magnitude):
    # g = 10, m = 1: F_bar = [0, 0, u_z + 10], exactly the bound thrust_min = 2 N or
    # thrust_max = 12 N, so the range does not act.
    limits = CommandLimits(np.zeros(3), 0.0, 2.0, 12.0)
    _, force, flags = limits.apply(np.array([0.0, 0.0, u_z]), 1.0, 10.0)
    np.testing.assert_array_equal(force, [0.0, 0.0, magnitude])
    assert not flags.thrust


def test_a_batch_with_degenerate_rows_raises_no_numpy_warning():
    # Rows a limit leaves alone, a zero force, and thrust along the heading share a batch with
    # rows the limits change: the guards keep 0 / 0 out of every row.
    limits = CommandLimits(np.zeros(3), 0.3, 1.0, 0.0)
    u = np.array([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [0.0, 0.0, -10.0], [0.0, 0.0, -9.5]])
    forces = np.array([[0.0, 0.0, 10.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.0, 5.0]])
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        _, _, flags = limit_command(limits, u, 1.0, 10.0)
        thrust_and_attitude(forces, 0.0)
    assert flags[:, 1].tolist() == [False, True, False, False]
    assert flags[:, 2].tolist() == [False, False, True, True]
