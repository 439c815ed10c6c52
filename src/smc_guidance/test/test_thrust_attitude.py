"""F_bar to setpoints (Section 3.5) and the optional command limits."""

import numpy as np
import pytest

from quad_common.rotations import quat_to_matrix
from smc_guidance.guidance_law import SmcGuidance
from smc_guidance.guidance_params import GuidanceConfig
from smc_guidance.thrust_attitude import CommandLimits, thrust_and_attitude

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
    assert not flags.any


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
