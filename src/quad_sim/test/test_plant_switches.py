"""
The plant's ablation switches: no motor lag, ideal attitude response, no ground contact.

Each is checked against numbers derived by hand from eqs. 1-2 with Table 1's vehicle
(m = 1 kg, k_f = 3.13e-5 N s^2, g = 9.81 m/s^2), and the batched plant against the single one
with every switch on. RK4 integrates a constant acceleration exactly, so the tolerances are
rounding: a few ulps of the numbers involved.
"""

import math

import numpy as np
import pytest
from quad_common.params import ConfigError
from quad_sim.plant_params import PlantConfig
from quad_sim.quadrotor import Quadrotor, QuadrotorBatch

MS = 1_000_000  # ns
ALOFT = {'initial_position': [0.0, 0.0, 100.0]}   # far above the ground: free flight
ZERO3 = np.zeros(3)
KF, G = 3.13e-5, 9.81


def plant(**values) -> Quadrotor:
    return Quadrotor(PlantConfig.from_params(values))


def test_without_motor_lag_the_rotors_take_their_command_at_once():
    quad = plant(motor_time_constant=0.0, **ALOFT)
    command = np.full(4, 300.0)
    quad.advance(command, ZERO3, 1 * MS)
    np.testing.assert_array_equal(quad.rotor_speeds, command)
    quad.advance(command, ZERO3, 9 * MS)
    # a_z = 4 k_f w^2 / m - g = 4 * 3.13e-5 * 300^2 - 9.81 = 1.458 m/s^2 from t = 0 on
    a_z = 4.0 * KF * 300.0 ** 2 - G
    assert math.isclose(a_z, 1.458, rel_tol=1e-12)
    assert math.isclose(quad.velocity[2], a_z * 0.01, rel_tol=1e-12)
    assert math.isclose(quad.position[2], 100.0 + 0.5 * a_z * 0.01 ** 2, rel_tol=1e-15)


def test_with_the_motor_lag_the_rotors_follow_a_first_order_response():
    quad = plant(**ALOFT)  # tau = 0.01 s (Table 1)
    quad.advance(np.full(4, 300.0), ZERO3, 1 * MS)
    # w(1 ms) = 300 (1 - exp(-0.1)) = 28.549 rad/s; RK4's error at h / tau = 0.1: ~1e-7
    np.testing.assert_allclose(quad.rotor_speeds, 300.0 * (1.0 - math.exp(-0.1)), rtol=1e-6)


def test_ideal_attitude_follows_the_setpoint_and_the_thrust_command():
    quad = plant(ideal_attitude=True, **ALOFT)
    roll = 0.3
    setpoint = np.array([math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2)])
    # the rotor command is ignored: thrust 12 N along the setpoint's body z at once
    quad.advance(np.zeros(4), np.array([0.1, 0.0, 0.0]), 10 * MS, 12.0, setpoint)
    np.testing.assert_allclose(quad.quaternion, setpoint, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(quad.body_rates, ZERO3)
    # rolled +0.3 rad about x, body z is [0, -sin 0.3, cos 0.3]: a = F / m + F^d / m + g_G
    a = np.array([0.1, -12.0 * math.sin(roll), 12.0 * math.cos(roll) - G])
    np.testing.assert_allclose(quad.velocity, a * 0.01, rtol=1e-12, atol=1e-17)
    np.testing.assert_allclose(quad.position, [0.0, 0.0, 100.0] + 0.5 * a * 0.01 ** 2,
                               rtol=1e-15, atol=1e-17)


def test_ideal_attitude_needs_the_setpoint():
    quad = plant(ideal_attitude=True, **ALOFT)
    with pytest.raises(ValueError, match='required by an ideal_attitude plant'):
        quad.advance(np.zeros(4), ZERO3, 10 * MS)
    level = np.array([0.0, 0.0, 0.0, 1.0])
    for thrust, attitude in ((9.81, None), (None, level)):       # one of the two missing
        with pytest.raises(ValueError, match='required by an ideal_attitude plant'):
            quad.advance(np.zeros(4), ZERO3, 10 * MS, thrust, attitude)
    for thrust in (math.nan, np.array([9.81])):        # not finite; an array, not a number
        with pytest.raises(ValueError, match='thrust_command: expected a finite number'):
            quad.advance(np.zeros(4), ZERO3, 10 * MS, thrust, level)


def test_ideal_attitude_on_the_ground_lifts_only_when_the_thrust_command_exceeds_the_weight():
    level = np.array([0.0, 0.0, 0.0, 1.0])
    quad = plant(ideal_attitude=True)
    quad.advance(np.zeros(4), ZERO3, 100 * MS, 9.8, level)   # 9.8 N < m g = 9.81 N
    np.testing.assert_array_equal(quad.position, ZERO3)
    quad.advance(np.zeros(4), ZERO3, 100 * MS, 10.81, level)  # a_z = 1 m/s^2 for 0.1 s
    assert math.isclose(quad.position[2], 0.5 * 1.0 * 0.1 ** 2, rel_tol=1e-12)


def test_ideal_attitude_at_exactly_the_weight_stays_held_on_the_ground():
    # thrust command m g = 1.5 kg x 9.81 m/s^2: the net vertical force is 0, not upward, so the
    # ground keeps holding the vehicle and the 0.2 N sideways wind does not slide it
    level = np.array([0.0, 0.0, 0.0, 1.0])
    quad = plant(ideal_attitude=True, mass=1.5)
    quad.advance(np.zeros(4), np.array([0.2, 0.0, 0.0]), 100 * MS, 1.5 * G, level)
    np.testing.assert_array_equal(quad.position, ZERO3)
    np.testing.assert_array_equal(quad.velocity, ZERO3)


def test_without_ground_contact_the_vehicle_falls_through_z_0():
    quad = plant(ground_contact=False)
    quad.advance(np.zeros(4), ZERO3, 100 * MS)
    # free fall from rest: z = -g t^2 / 2 = -0.04905 m, v_z = -g t = -0.981 m/s at t = 0.1 s
    assert math.isclose(quad.position[2], -0.5 * G * 0.1 ** 2, rel_tol=1e-12)
    assert math.isclose(quad.velocity[2], -G * 0.1, rel_tol=1e-12)
    assert not quad.on_ground                       # below z = 0 is not on the ground
    grounded = plant()
    grounded.advance(np.zeros(4), ZERO3, 100 * MS)
    np.testing.assert_array_equal(grounded.position, ZERO3)


def test_batch_rows_fly_as_single_plants_with_every_switch_on():
    config = PlantConfig.from_params({'motor_time_constant': 0.0, 'ideal_attitude': True,
                                      'ground_contact': False})
    rng = np.random.default_rng(3)
    n = 4
    batch = QuadrotorBatch(config, n)
    singles = [Quadrotor(config) for _ in range(n)]
    for _ in range(50):
        commands = rng.uniform(200.0, 320.0, (n, 4))
        winds = rng.uniform(-0.2, 0.2, (n, 3))
        thrusts = rng.uniform(8.0, 12.0, n)
        attitudes = rng.normal(0.0, 0.05, (n, 4)) + [0.0, 0.0, 0.0, 1.0]
        attitudes /= np.linalg.norm(attitudes, axis=1)[:, None]
        batch.advance(commands, winds, config.attitude_step_ns, thrusts, attitudes)
        for quad, *inputs in zip(singles, commands, winds, thrusts, attitudes):
            quad.advance(inputs[0], inputs[1], config.attitude_step_ns, inputs[2], inputs[3])
    for i, quad in enumerate(singles):
        np.testing.assert_array_equal(batch.state[i, :3], quad.position)
        np.testing.assert_array_equal(batch.state[i, 13:], quad.rotor_speeds)
    assert (batch.positions[:, 2] < 0.0).any()   # some went below z = 0: no ground


def test_quad_sim_node_refuses_the_ideal_attitude_in_one_line():
    from quad_sim.quad_sim_node import build_config
    with pytest.raises(ConfigError) as err:
        build_config({'ideal_attitude': True})
    assert str(err.value).startswith('quad_sim_node.ideal_attitude: expected false')
    assert '\n' not in str(err.value)
    plant_config, _, _ = build_config({'motor_time_constant': 0.0, 'ground_contact': False})
    assert plant_config.motor_time_constant == 0.0 and not plant_config.ground_contact
