"""The batched guidance, limits, setpoints and PD: row i is the single call on row i, exactly."""

import numpy as np
import pytest
from smc_guidance.attitude_pd import AttitudeConfig, AttitudePD
from smc_guidance.guidance_law import SmcGuidance, SmcGuidanceBatch
from smc_guidance.guidance_params import GuidanceConfig
from smc_guidance.thrust_attitude import CommandLimits, limit_command, thrust_and_attitude

LIMITED = {'control_input_limit': [0.8, 0.8, 0.0], 'max_tilt': 0.3, 'thrust_min': 9.0,
           'thrust_max': 11.0}


@pytest.mark.parametrize('values', [
    {}, {'yaw_reference': 0.7}, {'control_input_limit': [0.8, 0.8, 0.0]}, LIMITED],
    ids=['paper', 'yawed', 'u bound', 'limits on'])
def test_batched_smc_rows_equal_single_guidance_across_waypoint_switches(values):
    """
    Check that the single guidance runs on floats.

    (guidance_step_floats) unless a tilt or thrust limit is set, the batch on numpy: the issue
    allows 1e-9 between them; they agree exactly here.
    """
    config = GuidanceConfig.from_params(values)
    rng = np.random.default_rng(8)
    n = 6
    batch = SmcGuidanceBatch(config, n)
    singles = [SmcGuidance(config) for _ in range(n)]
    waypoints = np.array([[0.0, 0.0, 3.0], [3.0, 0.0, 3.0], [3.0, 3.0, 3.0]])
    active = np.zeros(n, dtype=int)
    for k in range(120):
        positions = rng.normal(0.0, 2.0, (n, 3))
        velocities = rng.normal(0.0, 1.0, (n, 3))
        active = np.minimum(active + (rng.random(n) < 0.05), 2)  # rows switch at their ticks
        command = batch.update(k, positions, velocities, waypoints[active])
        for i, single in enumerate(singles):
            c = single.update(k, positions[i], velocities[i], waypoints[active[i]])
            for name in ('sliding_surface', 'reaching_reference', 'control_input',
                         'applied_control_input', 'force', 'attitude'):
                np.testing.assert_array_equal(getattr(command, name)[i], getattr(c, name),
                                              f'{name}, row {i}, tick {k}')
            assert command.thrust[i] == c.thrust
            assert command.limited[i].tolist() == [c.limits.control_input, c.limits.tilt,
                                                   c.limits.thrust]
            assert bool(command.new_phase[i]) == (c.new_phase is not None)
    assert (active == 2).sum() > 1 and len(singles[0].phases) >= 1
    if 'control_input_limit' in values:
        assert command.limited.any()  # the limits acted, so their batched form was checked


def test_limit_command_rows_equal_command_limits_apply():
    limits = CommandLimits(np.array([0.8, 0.0, 2.0]), 0.25, 9.5, 10.5)
    rng = np.random.default_rng(3)
    u = rng.normal(0.0, 2.0, (200, 3))
    u[:5] = [[0.0, 0.0, -9.81], [0.0, 0.0, -20.0], [5.0, 0.0, -9.81], [0.1, 0.1, 0.0],
             [0.0, 0.0, 0.0]]  # zero force, downward force, horizontal only, small, hover
    applied, force, flags = limit_command(limits, u, 1.0, 9.81)
    for i in range(len(u)):
        a, f, flag = limits.apply(u[i], 1.0, 9.81)
        np.testing.assert_array_equal(applied[i], a)
        np.testing.assert_array_equal(force[i], f)
        assert flags[i].tolist() == [flag.control_input, flag.tilt, flag.thrust]
    assert flags.any(axis=0).all()  # every limit acted on some row


def test_batched_setpoints_equal_single_calls_including_degenerate_forces():
    forces = np.array([[0.0, 0.0, 9.81], [0.5, -0.2, 9.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0],
                       [0.0, 0.0, -4.0], [0.3, 0.3, -9.0], [-2.0, 0.0, 0.5]])
    for yaw in (0.0, 0.7, np.pi):
        thrust, attitude = thrust_and_attitude(forces, yaw)
        for i, force in enumerate(forces):
            t, q = thrust_and_attitude(force, yaw)
            assert thrust[i] == t
            np.testing.assert_array_equal(attitude[i], q)


def test_batched_pd_equals_single_calls():
    pd = AttitudePD(AttitudeConfig.from_params({}))
    rng = np.random.default_rng(5)
    attitude = rng.normal(size=(50, 4))
    attitude /= np.linalg.norm(attitude, axis=1)[:, None]
    setpoint = rng.normal(size=(50, 4))
    setpoint /= np.linalg.norm(setpoint, axis=1)[:, None]
    rates = rng.normal(0.0, 2.0, (50, 3))
    torque = pd.torque(attitude, rates, setpoint)
    np.testing.assert_array_equal(
        torque, [pd.torque(a, w, s) for a, w, s in zip(attitude, rates, setpoint)])


PAPER = GuidanceConfig.from_params({})


def test_batch_starts_a_phase_when_the_new_waypoint_is_lower_in_every_coordinate():
    # Landing: w4 = [6, 3, 3] -> w5 = [6, 3, 0] (Section 4.2), no coordinate grows. By hand
    # (s = r - w + v, eq. 12; eq. 21 with tau = 60): at k = 0 from rest at O towards w4,
    # s_0 = [-6, -3, -3]. At k = 1 with r = [5.8, 3, 2.9], v = [0.1, 0, -0.2]: row 0 switched to
    # w5, a new phase with s_0 = s_1 = [-0.1, 0, 2.7], so s_bar_1 = s_1; row 1 kept w4, so
    # s_bar_1 = 59/60 [-6, -3, -3] = [-5.9, -2.95, -2.95].
    batch = SmcGuidanceBatch(PAPER, 2)
    w4, w5 = [6.0, 3.0, 3.0], [6.0, 3.0, 0.0]
    batch.update(0, np.zeros((2, 3)), np.zeros((2, 3)), np.array([w4, w4]))
    command = batch.update(1, np.array([[5.8, 3.0, 2.9]] * 2), np.array([[0.1, 0.0, -0.2]] * 2),
                           np.array([w5, w4]))
    assert command.new_phase.tolist() == [True, False]
    # 1e-15 m: one rounding of each O(1) m term of s and of 59/60 s_0
    np.testing.assert_allclose(command.reaching_reference,
                               [[-0.1, 0.0, 2.7], [-5.9, -2.95, -2.95]], rtol=0, atol=1e-15)


def test_batch_restart_forgets_the_masked_rows_or_all():
    # From rest at O towards w1 = [0, 0, 3]: s_0 = [0, 0, -3] (eq. 12). At k = 1 at r = [0, 0, 1]
    # at rest, s_1 = [0, 0, -2]: a restarted row starts its phase there (s_bar_1 = s_1, eq. 21),
    # a kept row is on its old line, s_bar_1 = 59/60 s_0 = [0, 0, -2.95].
    batch = SmcGuidanceBatch(PAPER, 2)
    w1 = np.array([[0.0, 0.0, 3.0]] * 2)
    at_1m = np.array([[0.0, 0.0, 1.0]] * 2)
    batch.update(0, np.zeros((2, 3)), np.zeros((2, 3)), w1)
    batch.restart(np.array([False, True]))
    command = batch.update(1, at_1m, np.zeros((2, 3)), w1)
    assert command.new_phase.tolist() == [False, True]
    # 1e-15 m: 59/60 of 3 m rounded once
    np.testing.assert_allclose(command.reaching_reference[:, 2], [-2.95, -2.0], rtol=0,
                               atol=1e-15)
    batch.restart()
    command = batch.update(2, at_1m, np.zeros((2, 3)), w1)
    assert command.new_phase.tolist() == [True, True]
    np.testing.assert_array_equal(command.reaching_reference[:, 2], [-2.0, -2.0])
