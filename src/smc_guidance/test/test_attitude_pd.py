"""The saturated attitude PD of Section 4.1 (K_p = 40, K_d = 2)."""

import dataclasses

import numpy as np
import pytest
from quad_common.params import ConfigError
from quad_common.rotations import quat_multiply
from smc_guidance.attitude_pd import (attitude_error, AttitudeConfig, AttitudeNodeConfig,
                                      AttitudePD, level_attitude)

J_XX = 0.0171  # kg m^2, Table 1
PAPER = AttitudeConfig.from_params({})


def axis_angle(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.concatenate([np.sin(angle / 2) * axis, [np.cos(angle / 2)]])


def test_paper_gains_give_48_rad_s_and_damping_1_2():
    omega_n = np.sqrt(PAPER.kp / J_XX)
    zeta = PAPER.kd / (2.0 * np.sqrt(PAPER.kp * J_XX))
    assert omega_n == pytest.approx(48.37, abs=0.01)
    assert zeta == pytest.approx(1.209, abs=0.001)


def test_linearised_step_response_is_well_damped():
    # J theta'' = K_p (theta_d - theta) - K_d theta', a 0.02 rad step (below saturation),
    # integrated finely with semi-implicit Euler (dt = 1e-5 s, error << the checks below).
    theta, rate, target, dt = 0.0, 0.0, 0.02, 1e-5
    trace = []
    for _ in range(int(0.5 / dt)):
        accel = (PAPER.kp * (target - theta) - PAPER.kd * rate) / J_XX
        rate += accel * dt
        theta += rate * dt
        trace.append(theta)
    trace = np.array(trace)
    assert trace.max() <= target * 1.001  # zeta > 1: no overshoot beyond integration noise
    settled = np.flatnonzero(np.abs(trace - target) > 0.02 * target)
    settling_time = (settled[-1] + 1) * dt
    # 2 % settling of an overdamped pair: slow pole p = omega_n (zeta - sqrt(zeta^2 - 1)).
    omega_n, zeta = np.sqrt(PAPER.kp / J_XX), PAPER.kd / (2 * np.sqrt(PAPER.kp * J_XX))
    slow_pole = omega_n * (zeta - np.sqrt(zeta ** 2 - 1))
    assert settling_time < 5.0 / slow_pole < 0.25


@pytest.mark.parametrize('axis', [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, -2, 0.5]])
def test_attitude_error_is_the_rotation_to_the_setpoint(axis):
    current = axis_angle([0.3, 0.2, 1.0], 0.4)
    delta = axis_angle(axis, 0.05)
    setpoint = quat_multiply(current, delta)  # body-frame rotation by delta
    expected = 0.05 * np.asarray(axis) / np.linalg.norm(axis)
    # 2 sin(theta/2) vs theta: relative difference theta^2 / 24 = 1e-4 at 0.05 rad.
    np.testing.assert_allclose(attitude_error(current, setpoint), expected, rtol=2e-4, atol=1e-15)


def test_error_takes_the_short_way_for_either_quaternion_sign():
    current = axis_angle([1, 0, 0], 0.1)
    setpoint = axis_angle([1, 0, 0], 0.3)
    np.testing.assert_allclose(attitude_error(current, setpoint),
                               attitude_error(current, -setpoint), atol=1e-15)


def test_torque_is_pd_then_saturated():
    pd = AttitudePD(PAPER)
    level = np.array([0.0, 0.0, 0.0, 1.0])
    small = axis_angle([1, 0, 0], 0.01)
    torque = pd.torque(level, np.array([0.0, 0.5, 0.0]), small)
    expected_x = 40.0 * 2 * np.sin(0.005)
    np.testing.assert_allclose(torque, [expected_x, -1.0, 0.0], atol=1e-12)
    big = pd.torque(level, np.zeros(3), axis_angle([0, 0, 1], 1.0))
    np.testing.assert_allclose(big, [0.0, 0.0, 0.1])  # yaw saturates at torque_limit[2]


def test_one_attitude_on_floats_equals_its_row_of_a_batch():
    """
    Check that the single path (floats) and the batch path (numpy) do the same IEEE operations.

    Equal to the last bit, saturated or not, either quaternion sign.
    """
    rng = np.random.default_rng(5)
    attitudes = rng.normal(size=(50, 4))
    attitudes /= np.linalg.norm(attitudes, axis=1)[:, None]
    setpoints = rng.normal(size=(50, 4))
    setpoints /= np.linalg.norm(setpoints, axis=1)[:, None]
    setpoints[:5] = attitudes[:5] + rng.normal(0.0, 1e-4, (5, 4))   # small errors, unsaturated
    setpoints[:5] /= np.linalg.norm(setpoints[:5], axis=1)[:, None]
    rates = rng.normal(0.0, 0.5, (50, 3))
    rates[:5] *= 0.01
    pd = AttitudePD(PAPER)
    batch = pd.torque(attitudes, rates, setpoints)
    singles = np.array([pd.torque(a, r, s) for a, r, s in zip(attitudes, rates, setpoints)])
    np.testing.assert_array_equal(singles, batch)
    assert (np.abs(batch[:5]) < PAPER.torque_limit).all()
    assert (np.abs(batch) == PAPER.torque_limit).any()


def test_level_attitude_keeps_the_heading_and_drops_roll_and_pitch():
    yaw = axis_angle([0, 0, 1], 0.7)
    tilt = quat_multiply(axis_angle([0, 1, 0], 0.3), axis_angle([1, 0, 0], -0.2))
    tilted = quat_multiply(yaw, tilt)   # Z-Y-X Euler angles: yaw 0.7, pitch 0.3, roll -0.2
    np.testing.assert_allclose(level_attitude(tilted), axis_angle([0, 0, 1], 0.7), atol=1e-12)
    np.testing.assert_allclose(level_attitude(np.array([0.0, 0.0, 0.0, 1.0])),
                               [0.0, 0.0, 0.0, 1.0], atol=0.0)


def test_failsafe_parameters():
    config = AttitudeNodeConfig.from_params({})
    assert config.setpoint_timeout_ns == 500_000_000 and config.hover_thrust == 9.81
    with pytest.raises(ConfigError, match=r'^attitude_pd_node.setpoint_timeout: expected > '
                                          r'sampling_time \(0.1 s'):
        AttitudeNodeConfig.from_params({'setpoint_timeout': 0.1})
    with pytest.raises(ConfigError, match=r'^attitude_pd_node.setpoint_timeout: expected > '):
        AttitudeNodeConfig.from_params({'setpoint_timeout': 0.05})  # shorter than a tick too


def test_defaults_are_the_readme_values():
    # README parameter table: K_p = 40, K_d = 2 (Section 4.1); torque_limit [1, 1, 0.1] N m
    # and setpoint_latency_warning 30 ms (ours).
    config = AttitudeNodeConfig.from_params({})
    assert (config.pd.kp, config.pd.kd) == (40.0, 2.0)
    assert config.pd.torque_limit.tolist() == [1.0, 1.0, 0.1]
    assert config.setpoint_latency_warning_ns == 30_000_000


# Each bound of the declared ranges (what rclpy's range check and the README's "bad value" row
# enforce): a value at the bound, or just inside an open one, is taken; just beyond is refused.
# Lower bounds: K_p > 0 (a PD without P holds no attitude), K_d >= 0 (no negative damping),
# thrust and latencies >= 0; upper bounds are ours: 1e4 for the gains, 1e3 N, 60 s.
RANGE_EDGES = [('kp', 0.5, 0.0), ('kp', 1.0e4, 1.0001e4), ('kd', 0.0, -0.5),
               ('kd', 1.0e4, 1.0001e4), ('hover_thrust', 0.0, -0.5),
               ('hover_thrust', 1.0e3, 1000.5), ('setpoint_timeout', 60.0, 60.5),
               ('setpoint_latency_warning', 0.0, -0.5), ('setpoint_latency_warning', 60.0, 60.5)]


@pytest.mark.parametrize('name, taken, refused', RANGE_EDGES)
def test_parameter_range_edges(name, taken, refused):
    AttitudeNodeConfig.from_params({name: taken})
    with pytest.raises(ConfigError, match=rf'^attitude_pd_node.{name}: expected '):
        AttitudeNodeConfig.from_params({name: refused})


def test_configs_are_frozen():
    config = AttitudeNodeConfig.from_params({})
    for record in (config, config.pd):
        with pytest.raises(dataclasses.FrozenInstanceError):
            record.kp = 1.0


MOTOR_TIME_CONSTANT = 0.01  # s, Table 1


def sampled_step_torques(rate: float, step: float = 0.02, duration: float = 1.0) -> np.ndarray:
    """
    Return the PD's torque commands (N m, body x) after a roll setpoint step.

    The PD sampled at ``rate`` (Hz, zero-order hold) after a ``step`` (rad) roll setpoint, on
    one body axis with the motor lag.

    Plant: J theta'' = tau, tau' = (tau_c - tau) / t_m: the rotors' first-order lag (Table 1,
    t_m = 0.01 s) linearised about hover, where the torque is proportional to the rotor-speed
    difference. Discretised exactly over the hold h (a = 1 / t_m, e = exp(-a h)):
    theta+ = theta + h omega + (h / a - (1 - e) / a^2) tau / J
             + (h^2 / 2 - h / a + (1 - e) / a^2) tau_c / J,
    omega+ = omega + (1 - e) / a tau / J + (h - (1 - e) / a) tau_c / J,
    tau+ = e tau + (1 - e) tau_c.
    """
    pd = AttitudePD(AttitudeConfig.from_params({'attitude_rate': rate}))
    h, a = 1.0 / rate, 1.0 / MOTOR_TIME_CONSTANT
    e = np.exp(-a * h)
    theta = omega = tau = 0.0
    setpoint = axis_angle([1.0, 0.0, 0.0], step)
    torques = []
    for _ in range(int(round(duration * rate))):
        tau_c = pd.torque(axis_angle([1.0, 0.0, 0.0], theta), np.array([omega, 0.0, 0.0]),
                          setpoint)[0]
        torques.append(tau_c)
        theta, omega, tau = (
            theta + h * omega + ((h / a - (1 - e) / a ** 2) * tau
                                 + (h * h / 2 - h / a + (1 - e) / a ** 2) * tau_c) / J_XX,
            omega + ((1 - e) / a * tau + (h - (1 - e) / a) * tau_c) / J_XX,
            e * tau + (1 - e) * tau_c)
    return np.array(torques)


def significant_sign_changes(torques: np.ndarray) -> int:
    """
    Sign changes of the torque among the commands above 1 % of the first.

    (smaller ones are the settled tail, where rounding flips signs).
    """
    large = torques[np.abs(torques) > 0.01 * abs(torques[0])]
    return int(np.sum(large[1:] * large[:-1] < 0.0))


def rate_loop_pole(rate: float) -> float:
    """
    Return the sampled body-rate loop J (omega+ - omega) / h = -K_d omega.

    Pole 1 - K_d h / J.
    """
    return 1.0 - PAPER.kd / rate / J_XX


def test_the_sampled_pd_at_the_default_rate_does_not_chatter_after_a_setpoint_step():
    rate = PAPER.attitude_rate
    # near continuous time (1, 2 and 10 kHz) the PD with the motor lag changes sign 3 times
    assert significant_sign_changes(sampled_step_torques(rate)) <= 4   # "a few": one more
    assert 0.0 < rate_loop_pole(rate) < 1.0   # no alternating overshoot of the rate loop


def test_at_100_hz_the_sampled_pd_chatters():
    # regression of the old default: K_d h / J = 2 * 0.01 / 0.0171 = 1.17 > 1, the rate loop's
    # pole is -0.17 (it overshoots every step); with the motor lag the step response rings
    # at about 15 Hz for half a second
    assert rate_loop_pole(100.0) == pytest.approx(1.0 - 0.02 / 0.0171, rel=1e-12)
    assert rate_loop_pole(100.0) < 0.0
    assert significant_sign_changes(sampled_step_torques(100.0)) > 10
