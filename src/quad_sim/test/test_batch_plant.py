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
