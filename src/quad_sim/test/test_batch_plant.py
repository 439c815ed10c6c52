"""QuadrotorBatch and the batched allocation: row i is the single plant fed row i, bit for bit."""

import numpy as np
import pytest
from quad_sim.plant_params import PlantConfig
from quad_sim.quadrotor import Quadrotor, QuadrotorBatch
from quad_sim.rotor_allocation import RotorAllocation

CONFIG = PlantConfig.from_params({})
HOVER = float(np.sqrt(CONFIG.mass * CONFIG.gravity / (4.0 * CONFIG.thrust_coefficient)))


def test_batch_rows_fly_as_single_plants_through_ground_contact():
    rng = np.random.default_rng(2)
    n = 5
    batch = QuadrotorBatch(CONFIG, n)
    singles = [Quadrotor(CONFIG) for _ in range(n)]
    for step in range(300):  # 3 s: rows 0-1 stay on the ground a while, others lift and land
        level = np.array([0.9, 0.98, 1.03, 1.08, 1.2]) * HOVER * (1.0 if step < 150 else 0.85)
        commands = level[:, None] + rng.normal(0.0, 3.0, (n, 4))
        winds = rng.uniform(-0.2, 0.2, (n, 3))
        batch.advance(commands, winds, CONFIG.attitude_step_ns)
        for quad, command, wind in zip(singles, commands, winds):
            quad.advance(command, wind, CONFIG.attitude_step_ns)
        state = batch.state
        for i, quad in enumerate(singles):
            np.testing.assert_array_equal(state[i, :3], quad.position, f'row {i} step {step}')
            np.testing.assert_array_equal(state[i, 6:10], quad.quaternion)
            np.testing.assert_array_equal(state[i, 13:], quad.rotor_speeds)
    heights = batch.positions[:, 2]
    assert heights[0] == 0.0 and heights[-1] > 0.0   # both regimes were exercised
    assert np.array_equal(batch.velocities[0], np.zeros(3))


def test_batch_refuses_bad_inputs():
    batch = QuadrotorBatch(CONFIG, 3)
    with pytest.raises(ValueError, match='rotor_speed_commands'):
        batch.advance(np.zeros((2, 4)), np.zeros((3, 3)), CONFIG.attitude_step_ns)
    with pytest.raises(ValueError, match='rotor_speed_commands'):   # five rotors a row
        batch.advance(np.zeros((3, 5)), np.zeros((3, 3)), CONFIG.attitude_step_ns)
    with pytest.raises(ValueError, match='wind_forces'):
        batch.advance(np.zeros((3, 4)), np.full((3, 3), np.nan), CONFIG.attitude_step_ns)
    with pytest.raises(ValueError, match='duration_ns'):
        batch.advance(np.zeros((3, 4)), np.zeros((3, 3)), 1)
    with pytest.raises(ValueError):
        QuadrotorBatch(CONFIG, 0)


def test_batched_allocation_equals_single_calls_including_clipped_requests():
    allocation = RotorAllocation(CONFIG)
    rng = np.random.default_rng(4)
    thrust = rng.uniform(-2.0, 200.0, 40)  # some below 0, some above 4 k_f w_max^2 = 137 N
    torque = rng.normal(0.0, 0.5, (40, 3))
    speeds = allocation.rotor_speeds(thrust, torque)
    np.testing.assert_array_equal(
        speeds, [allocation.rotor_speeds(float(t), q) for t, q in zip(thrust, torque)])
    assert (speeds == 0.0).any() and (speeds == CONFIG.max_rotor_speed).any()
    total, moments = allocation.wrench(speeds)
    for i in range(40):
        single_total, single_moments = allocation.wrench(speeds[i])
        assert total[i] == single_total
        np.testing.assert_array_equal(moments[i], single_moments)
    with pytest.raises(ValueError):
        allocation.rotor_speeds(thrust[:3], torque)


def test_a_batch_of_one_plant_is_a_batch():
    assert QuadrotorBatch(CONFIG, 1).size == 1
    for n in (True, 2.5):                # a bool or a float is not a number of plants
        with pytest.raises(ValueError, match='n: expected a positive number of plants'):
            QuadrotorBatch(CONFIG, n)


def test_keep_shrinks_the_batch_to_the_rows_in_their_order():
    # three plants whose rotors were commanded 100, 200 and 300 rad/s for 10 ms: three
    # different states; keep([2, 0]) leaves the 300 then the 100 one
    batch = QuadrotorBatch(CONFIG, 3)
    batch.advance(np.repeat([[100.0], [200.0], [300.0]], 4, axis=1), np.zeros((3, 3)),
                  CONFIG.attitude_step_ns)
    before = batch.state
    batch.keep(np.array([2, 0]))
    assert batch.size == 2
    np.testing.assert_array_equal(batch.state, before[[2, 0]])
    for value, columns in ((batch.positions, slice(0, 3)), (batch.velocities, slice(3, 6)),
                           (batch.quaternions, slice(6, 10)), (batch.body_rates, slice(10, 13)),
                           (batch.rotor_speeds, slice(13, 17))):   # the module's slices
        np.testing.assert_array_equal(value, before[[2, 0], columns])
    with pytest.raises(ValueError, match='keep: expected at least one plant'):
        batch.keep(np.array([], dtype=int))


def test_batch_commands_are_clipped_to_zero_from_below():
    # a command of 0 or below leaves motors that are off at exactly 0 rad/s ([0, w_max])
    batch = QuadrotorBatch(CONFIG, 2)
    batch.advance(np.array([[0.0] * 4, [-50.0] * 4]), np.zeros((2, 3)), CONFIG.attitude_step_ns)
    np.testing.assert_array_equal(batch.rotor_speeds, np.zeros((2, 4)))


def test_batch_refusals_name_the_expected_shape():
    batch = QuadrotorBatch(CONFIG, 3)
    with pytest.raises(ValueError, match=r'finite numbers of shape \(3, 4\)'):
        batch.advance(np.zeros((2, 4)), np.zeros((3, 3)), CONFIG.attitude_step_ns)
    with pytest.raises(ValueError, match='rotor_speed_command: expected 4 finite numbers'):
        Quadrotor(CONFIG).advance(np.zeros(3), np.zeros(3), CONFIG.attitude_step_ns)


def test_ideal_attitude_batch_needs_one_thrust_per_plant():
    config = PlantConfig.from_params({'ideal_attitude': True})
    batch = QuadrotorBatch(config, 3)
    level = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
    for count in (2, 4):
        with pytest.raises(ValueError, match='thrust_command: expected 3 finite numbers'):
            batch.advance(np.zeros((3, 4)), np.zeros((3, 3)), config.attitude_step_ns,
                          np.full(count, 9.81), level)
