"""FastQuadrotor (the compiled single-vehicle plant) against the batched numpy plant."""

import numpy as np
import pytest
from quad_common.rotations import rotate
from quad_sim.fast_plant import FastQuadrotor
from quad_sim.plant_params import PlantConfig
from quad_sim.quadrotor import QuadrotorBatch
from quad_sim.rotor_allocation import RotorAllocation

CONFIG = PlantConfig.from_params({'attitude_rate': 500.0})
HOVER_THRUST = CONFIG.mass * CONFIG.gravity
TOLERANCE_M = 1e-9
"""The bound the issue states for a batch row against the single run (m). The two plants do
the same IEEE operations in the same order, so they agree far closer (to the last bit here);
1e-9 m leaves room for a compiler that orders a sum differently."""

# The cheap tests come first, the flights last: the mutation run (scripts/mutation_score.py)
# stops at the first failure, so a mutant only they catch is judged in a second.


def test_hover_wrench_gives_the_hover_rotor_speed_after_the_motor_lag():
    quad = FastQuadrotor(CONFIG)
    quad.advance(HOVER_THRUST, np.zeros(3), np.zeros(3), 1_000_000_000)   # 100 tau
    hover = np.sqrt(CONFIG.mass * CONFIG.gravity / (4.0 * CONFIG.thrust_coefficient))
    np.testing.assert_allclose(quad.rotor_speeds, hover, rtol=1e-12)   # 279.9 rad/s, e^-100


def test_body_velocity_is_the_world_velocity_seen_from_the_body():
    quad = FastQuadrotor(CONFIG)
    quad.advance(1.5 * HOVER_THRUST, np.array([0.02, -0.01, 0.005]), np.array([0.1, 0.0, 0.0]),
                 400_000_000)   # tilted, yawed and moving after 0.4 s
    world = quad.velocity
    assert np.linalg.norm(world) > 0.5 and abs(quad.quaternion[3]) < 0.9999
    np.testing.assert_allclose(rotate(quad.quaternion, quad.body_velocity), world,
                               rtol=0, atol=1e-14)   # a rotation and back: rounding only


def test_fast_plant_refuses_bad_inputs():
    quad = FastQuadrotor(CONFIG)
    with pytest.raises(ValueError, match='finite thrust'):
        quad.advance(float('nan'), np.zeros(3), np.zeros(3), CONFIG.attitude_step_ns)
    with pytest.raises(ValueError, match='finite thrust'):
        quad.advance(1.0, np.zeros(2), np.zeros(3), CONFIG.attitude_step_ns)
    with pytest.raises(ValueError, match='finite thrust'):
        quad.advance(1.0, np.zeros(3), [0.0, np.inf, 0.0], CONFIG.attitude_step_ns)
    for size in (2, 4):   # a component short or too many
        with pytest.raises(ValueError, match='finite thrust'):
            quad.advance(1.0, np.zeros(3), np.zeros(size), CONFIG.attitude_step_ns)
        with pytest.raises(ValueError, match='finite thrust'):
            quad.advance(1.0, np.zeros(size), np.zeros(3), CONFIG.attitude_step_ns)
    for duration in (1, -CONFIG.physics_step_ns, float(CONFIG.physics_step_ns), True):
        with pytest.raises(ValueError, match='duration_ns'):   # not a count of whole steps
            quad.advance(1.0, np.zeros(3), np.zeros(3), duration)


def test_ideal_attitude_plant_needs_the_setpoint():
    quad = FastQuadrotor(PlantConfig.from_params({'ideal_attitude': True}))
    with pytest.raises(ValueError, match='attitude_setpoint: required'):
        quad.advance(HOVER_THRUST, np.zeros(3), np.zeros(3), CONFIG.attitude_step_ns)


def test_zero_duration_changes_nothing():
    # duration_ns = 0 is a whole number (0) of physics steps: accepted, no step taken, so the
    # rotors stay at rest (0 rad/s) although the wrench asks for them to spin
    quad = FastQuadrotor(CONFIG)
    before = quad.state
    quad.advance(2.0 * HOVER_THRUST, np.zeros(3), np.zeros(3), 0)
    np.testing.assert_array_equal(quad.state, before)


def test_the_quaternion_is_a_unit_one_after_every_step_of_a_fast_roll():
    # RK4 does not keep |q| = 1 (on q_dot = q [w / 2, 0] its norm grows by about
    # (w h / 2)^6 / 144 a step: 1e-10 at 100 rad/s); the step divides all four components by
    # the norm. A 40 N thrust with an 8 N m roll torque request (one rotor off, its opposite
    # near 30 N: about 6 N m, J_x = 0.0171 kg m^2) spins it up to about 100 rad/s in 0.3 s.
    # Only the quaternion is divided: the batch row, which does the same, keeps the velocities
    # equal (a mutant that also divided v_z by the norm drifts by 1e-8 m/s in 0.3 s).
    config = PlantConfig.from_params({'ground_contact': False})
    quad, batch = FastQuadrotor(config), QuadrotorBatch(config, 1)
    torque = np.array([8.0, 0.0, 0.0])
    speeds = RotorAllocation(config).rotor_speeds(np.array([40.0]), torque[None, :])
    for _ in range(300):   # 1 ms physics steps
        quad.advance(40.0, torque, np.zeros(3), config.physics_step_ns)
        batch.advance(speeds, np.zeros((1, 3)), config.physics_step_ns)
        # 1e-14: the division rounds each component (|q| = 1 to a few ulps)
        assert abs(np.linalg.norm(quad.quaternion) - 1.0) < 1e-14
        # 1e-12: the same operations in the same order (equal to the last bit here); the
        # margin is for a compiler that orders a sum differently
        np.testing.assert_allclose(quad.state, batch.state[0], rtol=1e-12, atol=1e-12)
    assert abs(quad.body_rates[0]) > 50.0   # the rate the bound is about was reached


def test_at_exactly_its_weight_it_stays_held_on_the_ground():
    # Lift-off needs T R_zz + F_z - m g > 0: level (R_zz = 1), thrust 1 kg x 9.81 m/s^2 =
    # 9.81 N exactly (the ideal attitude response makes it the force), no vertical wind: 0,
    # so it is held, and a sideways wind does not slide it (held still: no free step).
    quad = FastQuadrotor(PlantConfig.from_params({'ideal_attitude': True}))
    level = np.array([0.0, 0.0, 0.0, 1.0])
    quad.advance(9.81, np.zeros(3), np.array([0.1, 0.0, 0.0]), 100 * CONFIG.physics_step_ns,
                 level)
    np.testing.assert_array_equal(quad.position, np.zeros(3))
    np.testing.assert_array_equal(quad.velocity, np.zeros(3))


def test_a_torque_free_spin_keeps_its_energy_and_angular_momentum():
    # Euler's equations with J_x != J_y: torque-free, J w_dot = -w x J w keeps the kinetic
    # energy w^T J w / 2 and |J w| (the world-frame angular momentum's length). Motors
    # without lag, the wrench's torque first 0.05 N m about x and y for 0.2 s, then 0: four
    # equal rotor speeds, whose torques cancel exactly.
    config = PlantConfig.from_params({'inertia': [0.0171, 0.03, 0.0286],
                                      'motor_time_constant': 0.0, 'ground_contact': False})
    j = np.array([0.0171, 0.03, 0.0286])
    quad = FastQuadrotor(config)
    quad.advance(HOVER_THRUST, np.array([0.05, 0.05, 0.0]), np.zeros(3), 200_000_000)
    w = quad.body_rates
    energy, momentum = w @ (j * w) / 2, np.linalg.norm(j * w)
    assert abs(w[0]) > 0.5 and abs(w[2]) > 1e-3   # spinning, and coupled into z
    for _ in range(10):   # 1 s
        quad.advance(HOVER_THRUST, np.zeros(3), np.zeros(3), 100_000_000)
        w = quad.body_rates
        # 1e-10: RK4 at (w h)^5 = 1e-15 a step, and the rounding of 1000 steps
        assert w @ (j * w) / 2 == pytest.approx(energy, rel=1e-10)
        assert np.linalg.norm(j * w) == pytest.approx(momentum, rel=1e-10)


def test_falling_with_the_motors_off_it_follows_wind_and_gravity_by_hand():
    # Motors off (no wrench: every rotor command 0), no ground, 2 kg, a constant wind F: the
    # acceleration is a = F / m + g_G = [0.15, -0.25, 0.1 - 9.81] m/s^2 (eq. 1), and RK4 is
    # exact on a constant acceleration: after t = 0.5 s, r = a t^2 / 2, v = a t.
    config = PlantConfig.from_params({'mass': 2.0, 'ground_contact': False})
    quad = FastQuadrotor(config)
    quad.advance(0.0, np.zeros(3), np.array([0.3, -0.5, 0.2]), 500 * config.physics_step_ns)
    a = np.array([0.15, -0.25, 0.1 - 9.81])
    # 1e-12: 500 steps, each rounding O(1) terms
    np.testing.assert_allclose(quad.position, a * 0.5 ** 2 / 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(quad.velocity, a * 0.5, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(quad.rotor_speeds, np.zeros(4))


def test_a_vehicle_with_unit_coefficients_hovers_on_m_g():
    # k_f = 1 N s^2 and k_t = 1 N m s^2 (allocation entries of exactly 1 and -1 must count like
    # any other), motors without lag: the hover wrench m g gives w = sqrt(m g / 4 k_f) = 1.566
    # rad/s per rotor, whose thrust 4 k_f w^2 is m g again and whose drag moments cancel
    # (k_t (w1^2 - w2^2 + w3^2 - w4^2) = 0), so from rest at z = 1 m it stays there, unturned.
    config = PlantConfig.from_params({'thrust_coefficient': 1.0, 'moment_coefficient': 1.0,
                                      'motor_time_constant': 0.0, 'ground_contact': False,
                                      'initial_position': [0, 0, 1]})
    quad = FastQuadrotor(config)
    quad.advance(HOVER_THRUST, np.zeros(3), np.zeros(3), 1_000_000_000)
    np.testing.assert_allclose(quad.rotor_speeds, np.sqrt(9.81 / 4.0), rtol=1e-15)
    # 1e-12 m: the square root rounds w, so 4 k_f w^2 - m g is a few ulps of 9.81 N
    np.testing.assert_allclose(quad.position, [0.0, 0.0, 1.0], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(quad.body_rates, np.zeros(3))   # equal squares: exactly 0


@pytest.mark.parametrize('axis', [0, 1], ids=['about x', 'about y'])
@pytest.mark.parametrize('thrust, lifts', [
    (20.0, False),    # 20 N x cos 60 deg = 10 N < m g = 14.715 N
    (40.0, True),     # 40 N x cos 60 deg = 20 N > 14.715 N
])
def test_a_tilted_vehicle_on_the_ground_lifts_off_on_its_vertical_thrust(axis, thrust, lifts):
    # quad_sim.quadrotor's rule in the compiled plant: resting, only T R_zz = T (1 - 2 (x^2 +
    # y^2)) = T cos 60 deg counts against the weight of 1.5 kg. The ideal attitude response
    # holds the body at the setpoint, rolled or pitched by 60 deg, with the thrust command.
    quad = FastQuadrotor(PlantConfig.from_params({'ideal_attitude': True, 'mass': 1.5}))
    tilt = np.zeros(4)
    tilt[axis], tilt[3] = np.sin(np.pi / 6), np.cos(np.pi / 6)
    quad.advance(thrust, np.zeros(3), np.zeros(3), 100 * CONFIG.physics_step_ns, tilt)
    assert bool(quad.position[2] > 0.0) is lifts
    if not lifts:
        np.testing.assert_array_equal(quad.velocity, np.zeros(3))   # held still


@pytest.mark.parametrize('rate', [100.0, 500.0, 1000.0])
def test_fast_plant_flies_as_a_batch_row_through_ground_contact(rate):
    config = PlantConfig.from_params({'attitude_rate': rate})
    rng = np.random.default_rng(3)
    n = 4
    batch = QuadrotorBatch(config, n)
    singles = [FastQuadrotor(config) for _ in range(n)]
    allocation = RotorAllocation(config)
    steps = int(3e9 // config.attitude_step_ns)   # 3 s: lift-off, flight, landing
    for step in range(steps):
        late = 0.8 if step > steps // 2 else 1.0   # a lower thrust: the first two land
        level = np.array([0.95, 1.04, 1.1]) * HOVER_THRUST * late
        level = np.append(level, 15.0 * HOVER_THRUST)   # > 4 k_f w_max^2 = 137 N
        thrusts = level + rng.normal(0.0, 0.3, n)
        torques = rng.normal(0.0, 0.02, (n, 3))
        winds = rng.uniform(-0.2, 0.2, (n, 3))
        batch.advance(allocation.rotor_speeds(thrusts, torques), winds,
                      config.attitude_step_ns)
        for quad, thrust, torque, wind in zip(singles, thrusts, torques, winds):
            quad.advance(float(thrust), torque, wind, config.attitude_step_ns)
        for i, quad in enumerate(singles):
            assert np.abs(batch.positions[i] - quad.position).max() <= TOLERANCE_M
            np.testing.assert_allclose(batch.state[i], quad.state, rtol=0, atol=1e-9)
    heights = batch.positions[:, 2]
    assert heights[0] == 0.0 and heights[3] > 1.0   # resting and flying were both exercised
    # the commands were clipped to w_max: after 300 motor time constants the rotors sit there
    np.testing.assert_allclose(batch.rotor_speeds[3], CONFIG.max_rotor_speed, rtol=1e-9)


@pytest.mark.parametrize('switches', [{'motor_time_constant': 0.0}, {'ground_contact': False},
                                      {'ideal_attitude': True},
                                      {'motor_time_constant': 0.0, 'ideal_attitude': True,
                                       'ground_contact': False}])
def test_each_plant_switch_flies_as_in_the_batch_row(switches):
    """
    Check the ablation's switches (issue 9) in the compiled plant.

    The same flight as a batch row with the same switches, resting, lifting off, flying and (ground
    off) sinking below z = 0.
    """
    config = PlantConfig.from_params({'attitude_rate': 500.0, **switches})
    rng = np.random.default_rng(5)
    n = 3
    batch = QuadrotorBatch(config, n)
    singles = [FastQuadrotor(config) for _ in range(n)]
    allocation = RotorAllocation(config)
    steps = int(2e9 // config.attitude_step_ns)   # 2 s
    for step in range(steps):
        late = 0.7 if step > steps // 2 else 1.0   # below hover in the second half
        thrusts = np.array([0.9, 1.05, 1.2]) * HOVER_THRUST * late + rng.normal(0.0, 0.3, n)
        torques = rng.normal(0.0, 0.02, (n, 3))
        winds = rng.uniform(-0.2, 0.2, (n, 3))
        setpoints = np.array([rotate_about_x(a) for a in rng.normal(0.0, 0.1, n)])
        batch.advance(allocation.rotor_speeds(thrusts, torques), winds,
                      config.attitude_step_ns, thrusts, setpoints)
        for i, quad in enumerate(singles):
            quad.advance(float(thrusts[i]), torques[i], winds[i], config.attitude_step_ns,
                         setpoints[i])
            np.testing.assert_allclose(batch.state[i], quad.state, rtol=0, atol=TOLERANCE_M)
    heights = batch.positions[:, 2]
    if config.ground_contact:
        assert heights[0] == 0.0 and heights[2] > 0.1   # resting and flying
    else:
        assert heights.min() < 0.0   # it sank below z = 0: no ground


def rotate_about_x(angle: float) -> np.ndarray:
    """[x, y, z, w] of a roll by ``angle`` (rad)."""
    return np.array([np.sin(angle / 2), 0.0, 0.0, np.cos(angle / 2)])
