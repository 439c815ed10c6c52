"""Free-flight dynamics (eqs. 1-2, Euler, quaternion kinematics, motor lag) and the RK4 order."""

import math

import numpy as np
import pytest
from quad_common.rotations import quat_normalize, quat_to_matrix
from quad_sim.plant_params import PlantConfig
from quad_sim.quadrotor import (BODY_RATES, DynamicsConstants, initial_state, POSITION, Quadrotor,
                                QUATERNION, rk4_step, ROTOR_SPEEDS, state_derivative, VELOCITY)

ALOFT = {'initial_position': [1.0, -2.0, 100.0]}   # far above the ground: free flight only
ZERO3, ZERO4 = np.zeros(3), np.zeros(4)


def aloft(paper_values, **overrides) -> PlantConfig:
    return PlantConfig.from_params({**paper_values, **ALOFT, **overrides})


def test_hover_state_is_an_equilibrium(paper_values):
    config = aloft(paper_values, initial_yaw=0.7)
    hover = math.sqrt(config.mass * config.gravity / (4.0 * config.thrust_coefficient))
    state = initial_state(config)
    state[ROTOR_SPEEDS] = hover
    derivative = state_derivative(state, np.full(4, hover), ZERO3,
                                  DynamicsConstants.from_config(config))
    # the thrust k_f w^2 sums to m g up to a few ulps of g ~ 1e-15 m/s^2
    np.testing.assert_allclose(derivative, 0.0, atol=1e-12)
    wind = np.array([0.1, -0.2, 0.05])
    with_wind = state_derivative(state, np.full(4, hover), wind,
                                 DynamicsConstants.from_config(config))
    # eq. 1: the disturbance adds F_G^d / m, in the world frame, whatever the heading
    np.testing.assert_allclose(with_wind[VELOCITY], wind / config.mass, atol=1e-12)


def test_signs_roll_torque_tilted_thrust_and_yaw(paper_values):
    config = aloft(paper_values)
    constants = DynamicsConstants.from_config(config)
    state = initial_state(config)
    roll = 0.3
    state[QUATERNION] = [math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2)]  # +0.3 rad about x
    state[ROTOR_SPEEDS] = [280.0, 290.0, 280.0, 270.0]
    derivative = state_derivative(state, state[ROTOR_SPEEDS], ZERO3, constants)
    kf, l, kt = 3.13e-5, 0.2, 7.5e-7
    thrust = kf * (280.0 ** 2 * 2 + 290.0 ** 2 + 270.0 ** 2)
    # rolled about +x, body z points to world -y: a = T [0, -sin, cos] / m - [0, 0, g]
    # (products of Table 1 constants: a few ulps)
    np.testing.assert_allclose(derivative[VELOCITY],
                               [0.0, -thrust * math.sin(roll), thrust * math.cos(roll) - 9.81],
                               rtol=1e-13, atol=1e-15)
    # rotor 2 (+y) faster than 4 (-y): tau_x = l k_f (w2^2 - w4^2) > 0; yaw from 2 and 4
    np.testing.assert_allclose(
        derivative[BODY_RATES],
        [l * kf * (290.0 ** 2 - 270.0 ** 2) / 0.0171, 0.0,
         kt * (290.0 ** 2 + 270.0 ** 2 - 2 * 280.0 ** 2) / 0.0286], rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize('inertia', [[0.0171, 0.0171, 0.0286], [0.0171, 0.0225, 0.0286]],
                         ids=['table1_symmetric', 'three_distinct'])
def test_torque_free_spin_conserves_world_angular_momentum_and_energy(paper_values, inertia):
    config = aloft(paper_values, inertia=inertia)
    constants = DynamicsConstants.from_config(config)
    state = initial_state(config)
    state[QUATERNION] = quat_normalize(np.array([0.1, 0.2, 0.3, 0.9]))
    state[BODY_RATES] = [1.0, -2.0, 3.0]          # not about a principal axis: it tumbles
    inertia_matrix = np.diag(inertia)

    def momentum_and_energy(s):
        w = s[BODY_RATES]
        return quat_to_matrix(s[QUATERNION]) @ inertia_matrix @ w, 0.5 * w @ inertia_matrix @ w

    momentum0, energy0 = momentum_and_energy(state)
    for _ in range(5000):                          # 5 s at 1 kHz, motors off, no wind
        state = rk4_step(state, ZERO4, ZERO3, constants, 1e-3)
    momentum, energy = momentum_and_energy(state)
    assert not np.allclose(state[BODY_RATES], [1.0, -2.0, 3.0], atol=0.1)  # it did move
    # RK4 at |w| h = 4e-3 rad per step: measured drift ~3e-13 of |L|; 1e-10 leaves margin
    np.testing.assert_allclose(momentum, momentum0, rtol=0, atol=1e-10 * np.linalg.norm(momentum0))
    assert energy == pytest.approx(energy0, rel=1e-10)
    # renormalised after every step: unit to rounding (RK4 alone drifts ~1e-12 here)
    assert abs(np.linalg.norm(state[QUATERNION]) - 1.0) < 1e-15


def test_free_fall_follows_constant_gravity(paper_values):
    quad = Quadrotor(aloft(paper_values))
    for second in range(1, 4):
        quad.advance(ZERO4, ZERO3, 1_000_000_000)
        # RK4 is exact for a quadratic in t; only rounding over 1000 steps/s remains (~1e-12)
        np.testing.assert_allclose(quad.position, [1.0, -2.0, 100.0 - 9.81 * second ** 2 / 2],
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(quad.velocity, [0.0, 0.0, -9.81 * second], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(quad.body_rates, ZERO3)


def test_a_2_kg_vehicle_hovers_at_its_weight_and_falls_at_g(paper_values):
    """Eq. 1 with m = 2 kg (every other test flies Table 1's m = 1 kg, where / m is silent)."""
    config = aloft(paper_values, mass=2.0)
    assert (config.gravity, config.thrust_coefficient) == (9.81, 3.13e-5)  # the hand numbers
    constants = DynamicsConstants.from_config(config)
    state = initial_state(config)
    # hover: 4 k_f w^2 = m g = 19.62 N, so w^2 = 19.62 / (4 * 3.13e-5) = 156709.3 (w = 395.9)
    hover = math.sqrt(19.62 / 1.252e-4)
    state[ROTOR_SPEEDS] = hover
    derivative = state_derivative(state, np.full(4, hover), ZERO3, constants)
    # the thrust sums to m g up to a few ulps of 19.62 N, / m: ~1e-15 m/s^2
    np.testing.assert_allclose(derivative, 0.0, atol=1e-12)
    # 9.81 N of thrust (1 kg's weight) and F_G^d = [0.3, -1, 0] N on 2 kg:
    # r_ddot = ([0.3, -1, 9.81]) / 2 + [0, 0, -9.81] = [0.15, -0.5, -4.905] m/s^2 (0.3, not
    # 0.5: 0.5 / 2 = 0.5^2 would not tell / m from ** m)
    half = math.sqrt(9.81 / 1.252e-4)
    state[ROTOR_SPEEDS] = half
    derivative = state_derivative(state, np.full(4, half), np.array([0.3, -1.0, 0.0]), constants)
    # 1e-12 relative: the four k_f w^2 rounded once each
    np.testing.assert_allclose(derivative[VELOCITY], [0.15, -0.5, -4.905], rtol=1e-12)
    # motors off: free fall at g, whatever the mass (RK4 exact for a quadratic, as above)
    quad = Quadrotor(config)
    quad.advance(ZERO4, ZERO3, 1_000_000_000)
    np.testing.assert_allclose(quad.position, [1.0, -2.0, 100.0 - 4.905], rtol=0, atol=1e-9)
    np.testing.assert_allclose(quad.velocity, [0.0, 0.0, -9.81], rtol=0, atol=1e-9)


def test_motor_step_response_is_first_order_lag(paper_values):
    config = aloft(paper_values)
    quad = Quadrotor(config)
    command = np.array([500.0, 400.0, 300.0, 200.0])
    z = 1e-3 / 0.01                                # h / tau
    rk4_factor = 1 - z + z ** 2 / 2 - z ** 3 / 6 + z ** 4 / 24   # RK4 of w' = -w / tau
    for n in range(1, 101):
        quad.advance(command, ZERO3, 1_000_000)
        # exactly RK4's polynomial, up to rounding of 100 steps
        np.testing.assert_allclose(quad.rotor_speeds, command * (1 - rk4_factor ** n), rtol=1e-12)
        # and the exact lag up to RK4's error: z^5/120 per step, at most ~3.4e-7 of w_cmd
        np.testing.assert_allclose(quad.rotor_speeds, command * (1 - math.exp(-n * z)),
                                   rtol=0, atol=5e-7 * command.max())


def test_command_above_max_speed_is_clipped(paper_values):
    config = aloft(paper_values)
    quad = Quadrotor(config)
    quad.advance(np.full(4, 5000.0), ZERO3, 200_000_000)   # 20 time constants
    assert (quad.rotor_speeds <= config.max_rotor_speed).all()
    # 20 tau: the remaining gap is e^-20 ~ 2e-9 of w_max
    np.testing.assert_allclose(quad.rotor_speeds, config.max_rotor_speed, rtol=1e-8)


def test_rk4_error_falls_at_fourth_order(paper_values):
    config = aloft(paper_values, inertia=[0.0171, 0.0225, 0.0286])
    constants = DynamicsConstants.from_config(config)
    start = initial_state(config)
    start[BODY_RATES] = [2.0, -3.0, 4.0]
    start[ROTOR_SPEEDS] = [300.0, 320.0, 280.0, 260.0]
    command = np.array([400.0, 250.0, 350.0, 300.0])   # unequal: torques, and a motor lag
    wind = np.array([0.1, -0.2, 0.05])

    def integrate(steps):
        state = start.copy()
        for _ in range(steps):
            state = rk4_step(state, command, wind, constants, 0.2 / steps)
        return state

    reference = integrate(6400)                     # h = 31.25 us: error ~1e-14, negligible
    errors = [np.abs(integrate(steps) - reference).max() for steps in (100, 200, 400)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # measured 4.09 and 4.05 (the h^5 term still shows at h = 2 ms); a 3rd-order or
    # 5th-order method would land outside
    assert ((orders > 3.8) & (orders < 4.3)).all(), orders


def test_advance_in_free_flight_is_plain_rk4(paper_values):
    config = aloft(paper_values, initial_yaw=0.4)
    quad = Quadrotor(config)
    constants = DynamicsConstants.from_config(config)
    command, wind = np.array([300.0, 290.0, 310.0, 280.0]), np.array([0.1, 0.05, -0.1])
    state = initial_state(config)
    for _ in range(50):
        state = rk4_step(state, command, wind, constants, 1e-3)
    quad.advance(command, wind, 50_000_000)
    np.testing.assert_array_equal(quad.position, state[POSITION])
    np.testing.assert_array_equal(quad.quaternion, state[QUATERNION])
    np.testing.assert_array_equal(quad.rotor_speeds, state[ROTOR_SPEEDS])


def test_dynamics_constants_default_to_the_motor_lag_and_the_ground():
    constants = DynamicsConstants(mass=1.0, gravity=9.81, inertia=(1.0, 1.0, 1.0),
                                  inverse_inertia=(1.0, 1.0, 1.0),
                                  inverse_motor_time_constant=100.0,
                                  allocation_matrix=np.eye(4))
    assert constants.instant_motors is False and constants.ground_contact is True


def test_dynamics_constants_are_frozen_and_equal_only_to_themselves(paper_values):
    # an array field has no single truth value: equality is identity, and it hashes
    config = PlantConfig.from_params(paper_values)
    constants = DynamicsConstants.from_config(config)
    assert constants != DynamicsConstants.from_config(config) and {constants: 1}[constants] == 1
    with pytest.raises(AttributeError):
        constants.mass = 2.0
