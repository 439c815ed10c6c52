"""Ground at z = 0: no sinking, no bouncing, held still until the thrust lifts it; advance()."""

import math

import numpy as np
import pytest
from quad_common.rotations import yaw_quaternion
from quad_sim.fast_plant import FastQuadrotor
from quad_sim.plant_params import PlantConfig
from quad_sim.quadrotor import DynamicsConstants, initial_state, lifts_off, Quadrotor, QUATERNION

MS = 1_000_000  # ns
ZERO3, ZERO4 = np.zeros(3), np.zeros(4)


def test_starts_at_rest_at_the_initial_pose_with_motors_off(paper_values):
    config = PlantConfig.from_params({**paper_values, 'initial_position': [1.0, 2.0, 0.0],
                                      'initial_yaw': 0.5})
    quad = Quadrotor(config)
    np.testing.assert_array_equal(quad.position, [1.0, 2.0, 0.0])
    np.testing.assert_array_equal(quad.quaternion, yaw_quaternion(0.5))
    for value in (quad.velocity, quad.body_rates, quad.rotor_speeds):
        np.testing.assert_array_equal(value, 0.0)
    assert quad.on_ground


def test_resting_below_hover_thrust_it_stays_exactly_put(paper_values):
    config = PlantConfig.from_params({**paper_values, 'initial_position': [1.0, 2.0, 0.0],
                                      'initial_yaw': 0.5})
    quad = Quadrotor(config)
    # all below the 279.9 rad/s hover speed, unequal (they make torque); sum k_f w^2 = 7.5 N,
    # plus the strongest updraft of Table 2, is still below m g = 9.81 N
    command = np.array([250.0, 260.0, 240.0, 230.0])
    wind = np.array([0.2, -0.2, 0.15])
    for _ in range(200):                                     # 2 s in attitude steps
        quad.advance(command, wind, 10 * MS)
        assert quad.on_ground
        np.testing.assert_array_equal(quad.position, [1.0, 2.0, 0.0])
        np.testing.assert_array_equal(quad.quaternion, yaw_quaternion(0.5))
        np.testing.assert_array_equal(quad.velocity, ZERO3)
        np.testing.assert_array_equal(quad.body_rates, ZERO3)
    # the motors did spin up meanwhile (200 time constants: at the command to rounding)
    np.testing.assert_allclose(quad.rotor_speeds, command, rtol=1e-12)


@pytest.mark.parametrize('command', [ZERO4, np.array([0.0, 200.0, 0.0, 200.0])],
                         ids=['motors_off', 'yaw_spinning'])
def test_dropped_from_one_metre_it_lands_without_sinking_or_bouncing(paper_values, command):
    # yaw_spinning: rotors 2 and 4 make 2.5 N (< m g) and a +z torque, so it lands turning
    config = PlantConfig.from_params({**paper_values, 'initial_position': [0.0, 0.0, 1.0]})
    quad = Quadrotor(config)
    wind = np.array([0.2, -0.1, 0.0])         # drifts sideways while falling
    landed_at_ms = None
    for ms in range(1, 1501):
        quad.advance(command, wind, MS)
        z = quad.position[2]
        assert z >= 0.0
        if landed_at_ms is None and quad.on_ground:
            landed_at_ms, landing_pose = ms, (quad.position, quad.quaternion)
            assert quad.velocity[2] == 0.0    # the touch-down step kills the downward speed
        if landed_at_ms is not None:
            assert z == 0.0, f'left the ground at {ms} ms'
    if not command.any():
        # z0 - g t^2 / 2 = 0 at t = sqrt(2 / g) = 451.5 ms; the step that crosses detects it
        assert landed_at_ms == math.ceil(1000 * math.sqrt(2 / 9.81))
    np.testing.assert_array_equal(quad.velocity, ZERO3)
    np.testing.assert_array_equal(quad.body_rates, ZERO3)
    assert landing_pose[0][0] > 0.01           # it did drift before touching down ...
    np.testing.assert_array_equal(quad.position, landing_pose[0])  # ... not after: friction
    np.testing.assert_array_equal(quad.quaternion, landing_pose[1])  # and no turning


def test_thrust_above_weight_lifts_it_off(paper_values):
    quad = Quadrotor(PlantConfig.from_params(paper_values))
    quad.advance(np.full(4, 320.0), ZERO3, 500 * MS)   # 4 k_f 320^2 = 12.8 N > m g
    assert not quad.on_ground
    assert quad.position[2] > 0.1 and quad.velocity[2] > 0.0


def test_a_2_kg_vehicle_stays_down_under_the_thrust_that_lifts_1_kg(paper_values):
    # k_f (2 * 330^2 + 2 * 310^2) = 12.83 N would lift Table 1's 1 kg (9.81 N) but not 2 kg
    # (m g = 19.62 N); rotors 1, 3 faster than 2, 4 make a yaw torque that a held vehicle
    # (ground friction) does not follow
    config = PlantConfig.from_params({**paper_values, 'mass': 2.0})
    quad = Quadrotor(config)
    start = quad.quaternion
    quad.advance(np.array([330.0, 310.0, 330.0, 310.0]), ZERO3, 500 * MS)
    assert quad.on_ground
    np.testing.assert_array_equal(quad.position, config.initial_position)
    np.testing.assert_array_equal(quad.quaternion, start)
    np.testing.assert_array_equal(quad.velocity, ZERO3)
    np.testing.assert_array_equal(quad.body_rates, ZERO3)


@pytest.mark.parametrize('speed, wind_z, lifts', [
    # 1.5 kg: m g = 14.715 N. 4 k_f 320^2 = 12.82 N alone stays down, with a 2 N updraft the
    # net force is 12.82 + 2 - 14.715 = +0.105 N: it lifts off
    (320.0, 2.0, True),
    # 4 k_f 350^2 = 15.337 N alone would lift it; a 1 N downdraft leaves 15.337 - 1 - 14.715 =
    # -0.378 N: it stays down
    (350.0, -1.0, False),
])
def test_the_vertical_wind_counts_in_the_lift_off_force(paper_values, speed, wind_z, lifts):
    quad = Quadrotor(PlantConfig.from_params({**paper_values, 'mass': 1.5}))
    quad.advance(np.full(4, speed), np.array([0.0, 0.0, wind_z]), 500 * MS)  # 50 time constants
    assert quad.on_ground is not lifts
    assert bool(quad.position[2] > 0.0) is lifts


@pytest.mark.parametrize('thrust, lifts', [
    (20.0, False),    # 20 N x cos 60 deg = 10 N < m g = 14.715 N
    (40.0, True),     # 40 N x cos 60 deg = 20 N > 14.715 N
])
def test_a_tilted_vehicle_on_the_ground_lifts_off_on_its_vertical_thrust(paper_values, thrust,
                                                                         lifts):
    # resting rolled by 60 deg (it landed so: the ground does not tip it), 1.5 kg: only
    # T R_zz = T cos 60 deg counts against the weight
    heavier = PlantConfig.from_params({**paper_values, 'mass': 1.5})
    constants = DynamicsConstants.from_config(heavier)
    state = initial_state(PlantConfig.from_params(paper_values))
    state[QUATERNION] = [math.sin(math.pi / 6), 0.0, 0.0, math.cos(math.pi / 6)]
    assert bool(lifts_off(state, ZERO3, constants, thrust)) is lifts


def test_a_negative_command_leaves_the_motors_off(paper_values):
    # clipped to [0, w_max]: -50 rad/s is 0, the rotors stay at exactly 0
    quad = Quadrotor(PlantConfig.from_params(paper_values))
    quad.advance(np.full(4, -50.0), ZERO3, 10 * MS)
    np.testing.assert_array_equal(quad.rotor_speeds, ZERO4)


def test_zero_duration_changes_nothing(paper_values):
    quad = Quadrotor(PlantConfig.from_params(paper_values))
    quad.advance(np.full(4, 500.0), ZERO3, 0)
    np.testing.assert_array_equal(quad.rotor_speeds, ZERO4)


@pytest.mark.parametrize('command, wind, duration_ns', [
    (ZERO4, ZERO3, 1_500_000),          # not a whole number of 1 ms steps
    (ZERO4, ZERO3, -MS),
    (ZERO4, ZERO3, 1e6),                # a float, not integer ns
    (np.zeros(3), ZERO3, MS),
    (np.zeros(5), ZERO3, MS),           # one rotor speed too many
    (ZERO4, np.zeros(4), MS),           # a wind of four components
    (ZERO4, np.array([0.0, np.nan, 0.0]), MS),
    (np.array([0.0, np.inf, 0.0, 0.0]), ZERO3, MS),
])
def test_advance_rejects_bad_arguments(paper_values, command, wind, duration_ns):
    quad = Quadrotor(PlantConfig.from_params(paper_values))
    with pytest.raises(ValueError):
        quad.advance(command, wind, duration_ns)


def test_accessors_return_copies(paper_values):
    quad = Quadrotor(PlantConfig.from_params(paper_values))
    quad.position[2] = -5.0
    quad.quaternion[3] = 0.0
    assert quad.position[2] == 0.0 and quad.quaternion[3] == 1.0


def test_a_step_that_ends_exactly_on_the_ground_leaves_no_downward_speed(paper_values):
    """
    Dropped (motors off, level, h = 1 ms) from the z0 that one RK4 step brings exactly to 0.0.

    The z stages' slopes are the velocities 0, -g h/2, -g h/2, -g h, so the step adds (((-g h/2 - g
    h/2) 2 + 0) - g h) h/6 = -g h^2 / 2, in this float order; z0 is that sum negated. The step that
    touches down must stop the fall (it kept v_z = -g h = -0.00981 m/s before: the mutation pass
    found it).
    """
    g, h = 9.81, 1e-3
    half = 0.0 + 0.5 * h * -g
    z0 = -(((half + half) * 2.0 + 0.0) + (0.0 + h * -g)) * (h / 6.0)
    for plant in (Quadrotor, FastQuadrotor):
        quad = plant(PlantConfig.from_params({**paper_values, 'initial_position': [0, 0, z0]}))
        if plant is Quadrotor:
            quad.advance(np.zeros(4), ZERO3, MS)
        else:
            quad.advance(0.0, ZERO3, ZERO3, MS)
        assert quad.position[2] == 0.0, plant      # exactly on the ground after the step
        assert quad.velocity[2] == 0.0, plant
