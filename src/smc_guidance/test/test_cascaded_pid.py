"""Known answers for the cascaded PID baseline (cascaded_pid.py) and the controller choice."""

import math

import numpy as np
import pytest
from quad_common.params import ConfigError
from smc_guidance.cascaded_pid import (BatchedCascadedPid, CascadedPid, PID_PARAMS, PidConfig,
                                       velocity_setpoint)
from smc_guidance.guidance_factory import (
    GUIDANCE_NODE_PARAMS, GuidanceSetup, make_batched_guidance, make_guidance)
from smc_guidance.guidance_law import SmcGuidance, SmcGuidanceBatch
from smc_guidance.sliding_mode import DiscreteModel

TUNED = PidConfig.from_params({})
ORIGIN = np.zeros(3)


def pid(**values) -> CascadedPid:
    return CascadedPid(PidConfig.from_params(values))


def test_defaults_are_the_tuned_gains_with_px4_counterparts():
    c = TUNED
    np.testing.assert_array_equal(c.position_gain, [0.5, 0.5, 1.0])     # MPC_XY_P 0.95 -> 0.5
    np.testing.assert_array_equal(c.velocity_gain, [1.8, 1.8, 4.0])     # MPC_*_VEL_P_ACC
    np.testing.assert_array_equal(c.integral_gain, [0.4, 0.4, 2.0])     # MPC_*_VEL_I_ACC
    np.testing.assert_array_equal(c.derivative_gain, [0.2, 0.2, 0.0])   # MPC_*_VEL_D_ACC
    assert (c.max_horizontal_speed, c.max_climb_rate, c.max_descent_rate) == (0.42, 0.42, 0.42)
    np.testing.assert_array_equal(c.integrator_limit, [2.0, 2.0, 9.81])
    assert c.sampling_time == 0.1 and c.mass == 1.0 and c.gravity == 9.81


def test_every_pid_parameter_is_documented_and_prefixed():
    names = [spec.name for spec in GUIDANCE_NODE_PARAMS]
    assert len(names) == len(set(names))
    for spec in PID_PARAMS:
        assert spec.name.startswith('pid_') and spec.unit and spec.description
        assert spec.source.startswith(('PX4 ', 'ours'))


# --- velocity setpoint: P on the position error, saturated ---------------------------------

def test_velocity_setpoint_unsaturated_is_kp_times_error():
    v = velocity_setpoint([0.2, -0.3, 0.1], TUNED.position_gain, 0.42, 0.42, 0.42)
    np.testing.assert_allclose(v, [0.1, -0.15, 0.1], rtol=0, atol=1e-15)


def test_horizontal_speed_saturates_along_the_error_direction():
    # error (3, 4) m: K_p |e| = 2.5 m/s, scaled to 0.42 m/s along (0.6, 0.8)
    v = velocity_setpoint([3.0, 4.0, 0.0], TUNED.position_gain, 0.42, 0.42, 0.42)
    np.testing.assert_allclose(v, [0.252, 0.336, 0.0], rtol=0, atol=1e-15)
    assert math.isclose(math.hypot(v[0], v[1]), 0.42, rel_tol=1e-15)


@pytest.mark.parametrize('error_z, expected', [(10.0, 3.0), (-10.0, -1.5), (1.0, 1.0),
                                               (-1.0, -1.0)])
def test_vertical_speed_saturates_at_climb_and_descent_limits(error_z, expected):
    # PX4's MPC_Z_VEL_MAX_UP 3 / MPC_Z_VEL_MAX_DN 1.5 m/s with K_p,z = 1
    v = velocity_setpoint([0.0, 0.0, error_z], np.array([1.0, 1.0, 1.0]), 12.0, 3.0, 1.5)
    assert v[2] == expected and v[0] == 0.0 and v[1] == 0.0


def test_controller_commands_the_saturated_climb_rate():
    # on the ground under w_1 = (0, 0, 3): v_sp,z = 0.42 m/s, a_sp,z = K_v,z 0.42 = 1.68 m/s^2
    c = pid().update(0, ORIGIN, ORIGIN, np.array([0.0, 0.0, 3.0]))
    np.testing.assert_allclose(c.control_input, [0.0, 0.0, 1.68], rtol=0, atol=1e-15)
    np.testing.assert_allclose(c.force, [0.0, 0.0, 11.49], rtol=0, atol=1e-14)


def test_batched_velocity_setpoint_broadcasts_over_rows():
    errors = np.array([[3.0, 4.0, 0.0], [0.2, -0.3, 0.1], [0.0, 0.0, -3.0]])
    v = velocity_setpoint(errors, TUNED.position_gain, 0.42, 0.42, 0.42)
    np.testing.assert_allclose(v, [[0.252, 0.336, 0.0], [0.1, -0.15, 0.1], [0.0, 0.0, -0.42]],
                               rtol=0, atol=1e-15)


# --- hover, integrator, anti-windup, derivative --------------------------------------------

@pytest.mark.parametrize('mass', [1.0, 1.5])
def test_hover_at_the_waypoint_gives_m_g_up(mass):
    w = np.array([6.0, 3.0, 3.0])
    c = pid(mass=mass).update(0, w, ORIGIN, w)
    np.testing.assert_array_equal(c.control_input, ORIGIN)
    np.testing.assert_allclose(c.force, [0.0, 0.0, mass * 9.81], rtol=1e-15)
    assert math.isclose(c.thrust, mass * 9.81, rel_tol=1e-15)
    np.testing.assert_allclose(c.attitude, [0.0, 0.0, 0.0, 1.0], atol=1e-15)
    np.testing.assert_array_equal(c.sliding_surface, ORIGIN)
    np.testing.assert_array_equal(c.reaching_reference, ORIGIN)
    assert not c.limits.any_active


def test_integrator_accumulates_ki_e_t():
    # At the waypoint, constant velocity v: e_v = -v, a_d = 0 (constant v)
    law, w = pid(), np.array([3.0, 0.0, 3.0])
    v = np.array([-0.1, 0.2, 0.05])
    per_tick = np.array([0.4 * 0.1 * 0.1, 0.4 * -0.2 * 0.1, 2.0 * -0.05 * 0.1])
    for k in range(5):
        c = law.update(k, w, v, w)
        np.testing.assert_allclose(law.integrator, (k + 1) * per_tick, rtol=1e-13)
    # a_sp at tick 4 = K_v e_v + I_4 (the integrator enters before it advances)
    np.testing.assert_allclose(c.control_input, [0.18, -0.36, -0.2] + 4 * per_tick, rtol=1e-13)


def test_integrator_clamp_holds_it_at_the_limit():
    law, w = pid(pid_xy_int_limit=0.01, pid_z_int_limit=0.02), np.array([3.0, 0.0, 3.0])
    v = np.array([-0.1, 0.2, 0.05])
    for k in range(50):
        law.update(k, w, v, w)
    np.testing.assert_array_equal(law.integrator, [0.01, -0.01, -0.02])
    c = law.update(50, w, v, w)
    np.testing.assert_allclose(c.control_input, [0.18 + 0.01, -0.36 - 0.01, -0.2 - 0.02],
                               rtol=1e-14)


def test_zero_integrator_limit_turns_the_integrator_off():
    law, w = pid(pid_xy_int_limit=0.0, pid_z_int_limit=0.0), np.array([3.0, 0.0, 3.0])
    for k in range(10):
        law.update(k, w, np.array([-0.1, 0.2, 0.05]), w)
    np.testing.assert_array_equal(law.integrator, ORIGIN)


def test_tracking_anti_windup_unwinds_while_a_limit_clips():
    # |u_x| <= 0.1: e_v,x = 0.5 gives a_sp,x = 0.9, u_app,x = 0.1, excess 0.8;
    # I_x = K_i (0.5 - (2 / 1.8) 0.8) T = 0.4 (0.5 - 0.8889) 0.1 = -0.015556 m/s^2
    law, w = pid(control_input_limit=[0.1, 0.0, 0.0]), np.array([3.0, 0.0, 3.0])
    c = law.update(0, w, np.array([-0.5, 0.0, 0.0]), w)
    assert math.isclose(c.control_input[0], 0.9, rel_tol=1e-15)
    assert math.isclose(c.applied_control_input[0], 0.1, rel_tol=1e-14)
    assert c.limits.control_input and not c.limits.tilt and not c.limits.thrust
    assert math.isclose(law.integrator[0], 0.4 * (0.5 - 2.0 / 1.8 * 0.8) * 0.1, rel_tol=1e-12)
    np.testing.assert_allclose(c.force, [0.1, 0.0, 9.81], rtol=1e-14)


def test_derivative_acts_on_the_measured_velocity_change():
    # v: 0 -> 0.1 m/s in one tick: a_d = 1 m/s^2, -K_d a_d = -0.2 m/s^2 on x
    law, w = pid(pid_xy_vel_i=0.0), np.array([3.0, 0.0, 3.0])
    first = law.update(0, w, ORIGIN, w)
    second = law.update(1, w, np.array([0.1, 0.0, 0.0]), w)
    np.testing.assert_array_equal(first.control_input, ORIGIN)  # no previous tick: a_d = 0
    assert math.isclose(second.control_input[0], 1.8 * -0.1 - 0.2 * 1.0, rel_tol=1e-14)


def test_restart_zeroes_integrator_and_derivative_memory():
    law, w = pid(), np.array([3.0, 0.0, 3.0])
    for k in range(3):
        law.update(k, w, np.array([0.1, 0.0, 0.0]), w)
    law.restart()
    np.testing.assert_array_equal(law.integrator, ORIGIN)
    c = law.update(3, w, np.array([0.1, 0.0, 0.0]), w)
    assert math.isclose(c.control_input[0], -0.18, rel_tol=1e-15)  # no I, no a_d
    assert c.new_phase is not None and c.new_phase.k_start == 3


def test_waypoint_switch_records_a_phase_and_keeps_the_integrator():
    law = pid()
    w1, w2 = np.array([0.0, 0.0, 3.0]), np.array([3.0, 0.0, 3.0])
    r, v = np.array([0.1, 0.0, 2.6]), np.array([0.0, 0.0, 0.4])
    first = law.update(0, r, v, w1)
    assert first.new_phase.condition_22 == () and first.new_phase.k_start == 0
    np.testing.assert_allclose(first.new_phase.s_0, (r - w1) + v, rtol=1e-15)
    assert law.update(1, r, v, w1).new_phase is None
    kept = law.integrator
    assert np.any(kept != 0.0)
    switched = law.update(2, r, v, w2)
    assert switched.new_phase.k_start == 2 and len(law.phases) == 2
    np.testing.assert_array_equal(switched.new_phase.waypoint, w2)
    # e = (2.9, 0, 0.4): v_sp = (0.42, 0, 0.4) (x saturated), e_v = (0.42, 0, 0), a_d = 0;
    # the integrator carried over from w1 is still in a_sp
    np.testing.assert_allclose(switched.control_input, [1.8 * 0.42, 0.0, 0.0] + kept,
                               rtol=1e-14, atol=1e-15)


# --- the closed loop on the design model (eq. 6) ---------------------------------------------

def fly_ideal(law: CascadedPid, start: np.ndarray, waypoint: np.ndarray, seconds: float):
    """Positions of the ZOH double integrator (eq. 6, f_k = 0) under the law, every tick."""
    model = DiscreteModel.zoh(0.1)
    x = np.concatenate([start, ORIGIN])
    path = [x[:3]]
    for k in range(int(round(seconds / 0.1))):
        u = law.update(k, x[:3], x[3:], waypoint).applied_control_input
        x = model.step(x, u, np.zeros(6))
        path.append(x[:3])
    return np.array(path)


@pytest.mark.parametrize('step', [[0.2, 0.0, 0.0], [0.0, 0.0, 0.2], [3.0, 0.0, 0.0],
                                  [0.0, 0.0, 3.0], [0.0, 0.0, -3.0], [3.0, 3.0, 3.0]])
def test_tuned_step_response_converges_without_overshoot(step):
    # small steps are flown unsaturated (K_p |e| < 0.42 m/s), 3 m steps at the speed limits
    step = np.array(step)
    path = fly_ideal(CascadedPid(TUNED), ORIGIN, step, 60.0)
    for axis in np.flatnonzero(step):
        along = path[:, axis] * np.sign(step[axis])          # progress towards the waypoint
        assert np.max(along) <= abs(step[axis]) + 1e-12     # never past it
    np.testing.assert_allclose(path[-1], step, atol=1e-4)    # converged


def closed_loop_matrix(kp: float, kv: float, ki: float, kd: float, t: float = 0.1):
    """One axis of the cascade on eq. 6 as x_{k+1} = A_cl x_k, x = [e, v, I, v_{k-1}]."""
    u = np.array([-kv * kp, -kv - kd / t, 1.0, kd / t])   # a_sp with e = r - w (w = 0)
    a = np.zeros((4, 4))
    a[0] = np.array([1.0, t, 0.0, 0.0]) + 0.5 * t * t * u
    a[1] = np.array([0.0, 1.0, 0.0, 0.0]) + t * u
    a[2] = [-ki * t * kp, -ki * t, 1.0, 0.0]
    a[3] = [0.0, 1.0, 0.0, 0.0]
    return a


@pytest.mark.parametrize('kp, overshoot', [(0.5, 0.0), (0.8, 0.0803)])
def test_small_step_overshoot_matches_the_closed_loop_matrix(kp, overshoot):
    # PX4's K_v 1.8, K_i 0.4, K_d 0.2: K_p,xy = 0.5 never passes the waypoint; the rejected
    # 0.8 overshoots by 8.03 % (from A_cl: the reason K_p,xy was lowered below it)
    law = pid(pid_xy_p=kp)
    path = fly_ideal(law, ORIGIN, np.array([0.2, 0.0, 0.0]), 60.0)
    a, x, predicted = closed_loop_matrix(kp, 1.8, 0.4, 0.2), np.array([-0.2, 0, 0, 0]), []
    for _ in range(600):
        predicted.append(x[0] + 0.2)
        x = a @ x
    np.testing.assert_allclose(path[:-1, 0], predicted, rtol=0, atol=1e-12)
    assert max(0.0, path[:, 0].max() - 0.2) == pytest.approx(0.2 * overshoot, abs=2e-5)
    assert np.all(np.abs(np.linalg.eigvals(a)) < 1.0)


def test_px4_derivative_adds_a_damped_nyquist_mode():
    poles = np.linalg.eigvals(closed_loop_matrix(0.5, 1.8, 0.4, 0.2))
    real_negative = poles[(np.abs(poles.imag) < 1e-12) & (poles.real < 0.0)]
    assert real_negative.size == 1 and -0.3 < real_negative[0].real < -0.2
    assert np.all(np.abs(poles) < 1.0)


# --- batched == per mission ------------------------------------------------------------------

@pytest.mark.parametrize('limits', [{}, {'control_input_limit': [0.3, 0.3, 0.0],
                                         'max_tilt': 0.05, 'thrust_max': 10.2}])
def test_batched_call_equals_per_mission_calls(limits):
    rng = np.random.default_rng(3)
    config = PidConfig.from_params(limits)
    n, ticks = 5, 25
    batch = BatchedCascadedPid(config, n)
    singles = [CascadedPid(config) for _ in range(n)]
    waypoints = rng.uniform(-3.0, 3.0, (n, 3))
    for k in range(ticks):
        positions = rng.uniform(-3.0, 3.0, (n, 3))
        velocities = rng.uniform(-1.0, 1.0, (n, 3))
        if k == 12:
            waypoints[1] += 1.0
            batch.restart(np.array([False, False, True, False, False]))
            singles[2].restart()
        step = batch.update(k, positions, velocities, waypoints)
        for i, law in enumerate(singles):
            c = law.update(k, positions[i], velocities[i], waypoints[i])
            np.testing.assert_array_equal(step.control_input[i], c.control_input)
            np.testing.assert_array_equal(step.applied_control_input[i], c.applied_control_input)
            np.testing.assert_array_equal(step.force[i], c.force)
            assert step.thrust[i] == c.thrust
            np.testing.assert_array_equal(step.attitude[i], c.attitude)
            np.testing.assert_array_equal(step.sliding_surface[i], c.sliding_surface)
            np.testing.assert_array_equal(step.limited[i], [c.limits.control_input,
                                                            c.limits.tilt, c.limits.thrust])
            np.testing.assert_array_equal(batch.integrator[i], law.integrator)
    if limits:
        assert step.limited.any()  # the limits were exercised


# --- parameters and the controller choice ----------------------------------------------------

@pytest.mark.parametrize('name, value, fragment', [
    ('pid_xy_p', 0.0, 'pid_xy_p: expected a finite number > 0'),
    ('pid_xy_p', -1.0, 'pid_xy_p: expected'),
    ('pid_z_p', math.nan, 'pid_z_p: expected'),
    ('pid_xy_vel_p', 'fast', 'pid_xy_vel_p: expected'),
    ('pid_xy_vel_p', 20.0, 'pid_xy_vel_p: expected < 2 / sampling_time (20 1/s'),
    ('pid_z_vel_p', 25.0, 'pid_z_vel_p: expected < 2 / sampling_time'),
    ('pid_xy_vel_i', -0.1, 'pid_xy_vel_i: expected a finite number >= 0'),
    ('pid_z_vel_d', math.inf, 'pid_z_vel_d: expected'),
    ('pid_xy_vel_max', 0.0, 'pid_xy_vel_max: expected a finite number > 0'),
    ('pid_z_vel_max_dn', [1.5], 'pid_z_vel_max_dn: expected a finite number'),
    ('pid_z_int_limit', -1.0, 'pid_z_int_limit: expected'),
    ('mass', 0.0, 'mass: expected'),
])
def test_invalid_pid_parameter(name, value, fragment):
    with pytest.raises(ConfigError) as err:
        PidConfig.from_params({name: value})
    message = str(err.value)
    assert message.startswith('smc_guidance_node.' + name) and fragment in message
    assert '\n' not in message
    with pytest.raises(ConfigError, match=rf'^smc_guidance_node\.{name}'):  # whichever runs
        GuidanceSetup.from_params({name: value, 'controller': 'smc'})


def test_controller_chooses_the_law():
    assert isinstance(make_guidance({}), SmcGuidance)
    assert isinstance(make_guidance({'controller': 'smc'}), SmcGuidance)
    law = make_guidance({'controller': 'pid', 'pid_xy_p': 0.7})
    assert isinstance(law, CascadedPid) and law.config.position_gain[0] == 0.7
    setup = GuidanceSetup.from_params({'controller': 'pid'})
    assert isinstance(make_guidance(setup), CascadedPid) and setup.sampling_time == 0.1


@pytest.mark.parametrize('value', ['PID', 'lqr', '', 3, None])
def test_controller_other_than_smc_or_pid_is_refused(value):
    with pytest.raises(ConfigError) as err:
        make_guidance({'controller': value})
    message = str(err.value)
    assert message.startswith('smc_guidance_node.controller: expected') and '\n' not in message


def test_batched_factory_matches_the_single_choice():
    assert isinstance(make_batched_guidance({}, 3), SmcGuidanceBatch)
    batch = make_batched_guidance({'controller': 'pid'}, 3)
    assert isinstance(batch, BatchedCascadedPid) and batch.n == 3
    with pytest.raises(ConfigError, match=r'^smc_guidance_node\.controller: expected one of '
                                          r"'smc', 'pid', got 'mpc'$"):
        make_batched_guidance({'controller': 'mpc'}, 3)
