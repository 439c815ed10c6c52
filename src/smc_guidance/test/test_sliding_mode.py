"""Known answers for the SMC law of Section 3 (eqs. 6-23), hand-derived from the paper."""

import dataclasses

import numpy as np
import pytest
from smc_guidance.guidance_law import (guidance_step, guidance_step_floats, SmcGuidance,
                                       SmcGuidanceBatch)
from smc_guidance.guidance_params import GuidanceConfig
from smc_guidance.sliding_mode import (check_condition_22, Condition22, control_input,
                                       DiscreteModel, DisturbanceBounds, force_command,
                                       reaching_reference, reference_state, SIGMA,
                                       sliding_variable)

I3 = np.eye(3)
PAPER = GuidanceConfig.from_params({})


def test_zoh_matrices_for_paper_sampling_time():
    model = DiscreteModel.zoh(0.1)
    expected_a = np.block([[I3, 0.1 * I3], [np.zeros((3, 3)), I3]])
    expected_b = np.vstack([0.005 * I3, 0.1 * I3])
    np.testing.assert_array_equal(model.A, expected_a)
    np.testing.assert_allclose(model.B, expected_b, rtol=0, atol=1e-17)  # 0.1**2/2 rounding
    np.testing.assert_array_equal(model.C, np.hstack([I3, np.zeros((3, 3))]))


def test_zoh_is_exact_for_constant_acceleration():
    # The double integrator under a held input is what ZOH discretises without error.
    model = DiscreteModel.zoh(0.1)
    x0, u = np.array([1.0, 2, 3, 0.5, -0.5, 0.25]), np.array([0.3, -1.0, 2.0])
    x1 = model.step(x0, u, np.zeros(6))
    np.testing.assert_allclose(x1[:3], x0[:3] + 0.1 * x0[3:] + 0.005 * u, atol=1e-15)
    np.testing.assert_allclose(x1[3:], x0[3:] + 0.1 * u, atol=1e-15)


def test_sigma_transpose_b_is_0_105_identity():
    model = DiscreteModel.zoh(0.1)
    np.testing.assert_allclose(SIGMA.T @ model.B, 0.105 * I3, rtol=1e-15)


def test_disturbance_bounds_from_table_2():
    bounds = DisturbanceBounds.from_forces([-0.2, -0.2, -0.15], [0.2, 0.2, 0.15], 1.0,
                                           DiscreteModel.zoh(0.1))
    np.testing.assert_allclose(bounds.delta_d, [0.021, 0.021, 0.01575], rtol=1e-14)
    np.testing.assert_allclose(bounds.d_0, 0.0, atol=1e-18)
    np.testing.assert_allclose(bounds.d_max, [0.021, 0.021, 0.01575], rtol=1e-14)
    np.testing.assert_allclose(bounds.d_min, [-0.021, -0.021, -0.01575], rtol=1e-14)


def test_asymmetric_bounds_shift_d0():
    bounds = DisturbanceBounds.from_forces([0.0, -0.4, 0.1], [0.2, 0.0, 0.3], 2.0,
                                           DiscreteModel.zoh(0.1))
    # gain = 0.105 / 2 per axis
    np.testing.assert_allclose(bounds.d_0, 0.0525 * np.array([0.1, -0.2, 0.2]), rtol=1e-14)
    np.testing.assert_allclose(bounds.delta_d, 0.0525 * np.array([0.1, 0.2, 0.1]), rtol=1e-14)


def test_sliding_variable_is_position_plus_velocity_error():
    x = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    s = sliding_variable(x, reference_state([0.5, 0.0, 3.5]))
    np.testing.assert_allclose(s, [0.6, 2.2, -0.2], atol=1e-15)


def test_reaching_reference_is_linear_then_zero():
    s0 = np.array([-3.0, 0.0, 1.5])
    tau = np.array([60, 30, 10])
    np.testing.assert_allclose(reaching_reference(5, 5, s0, tau), s0)
    np.testing.assert_allclose(reaching_reference(20, 5, s0, tau), [-2.25, 0.0, 0.0])
    np.testing.assert_allclose(reaching_reference(64, 5, s0, tau), [-0.05, 0.0, 0.0])
    np.testing.assert_array_equal(reaching_reference(65, 5, s0, tau), [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(reaching_reference(500, 5, s0, tau), [0.0, 0.0, 0.0])


def test_first_takeoff_command_by_hand():
    # At rest at O towards w1 = [0, 0, 3]: s_0 = [0, 0, -3]; s_bar_1 = 59/60 s_0;
    # u_z = (s_bar_1 + w_z - d0) / 0.105 = (3 - 2.95) / 0.105.
    model = DiscreteModel.zoh(0.1)
    x = np.zeros(6)
    x_ref = reference_state([0.0, 0.0, 3.0])
    s_bar_1 = reaching_reference(1, 0, sliding_variable(x, x_ref), np.array([60, 60, 60]))
    u = control_input(model, x, x_ref, s_bar_1, np.zeros(3))
    np.testing.assert_allclose(u, [0.0, 0.0, 0.05 / 0.105], rtol=1e-12)
    np.testing.assert_allclose(force_command(u, 1.0, 9.81), [0.0, 0.0, 9.81 + 0.05 / 0.105],
                               rtol=1e-12)


def test_control_input_with_asymmetric_disturbance_bounds_by_hand():
    # Eq. 23 with d_0 != 0. sigma^T A = [I3, (1 + T) I3], so with x = [1, 0, 2, 0.5, 0, -1]:
    # sigma^T A x = [1 + 0.55, 0, 2 - 1.1] = [1.55, 0, 0.9]; sigma^T x_bar_{k+1} = w = [2, 0, 3];
    # rhs = s_bar - [1.55, 0, 0.9] + [2, 0, 3] - d_0 = [0.74, 0.02, 1.895]; sigma^T B = 0.105 I3.
    model = DiscreteModel.zoh(0.1)
    x = np.array([1.0, 0.0, 2.0, 0.5, 0.0, -1.0])
    s_bar_next = np.array([0.3, 0.0, -0.2])
    d_0 = np.array([0.01, -0.02, 0.005])
    u = control_input(model, x, reference_state([2.0, 0.0, 3.0]), s_bar_next, d_0)
    # 1e-12: the O(1) terms of the bracket are each rounded once before the division
    np.testing.assert_allclose(u, np.array([0.74, 0.02, 1.895]) / 0.105, rtol=1e-12)


def test_condition_22_verdicts():
    delta = np.array([0.021, 0.021, 0.01575])
    verdicts = check_condition_22(np.array([3.0, 0.0, -0.5]), np.array([60, 60, 60]), delta)
    # 3 / 0.042 = 71.4 > 60; s0 = 0 is not applicable; 0.5 / 0.0315 = 15.9 < 60.
    assert verdicts == (Condition22.SATISFIED, Condition22.NOT_APPLICABLE, Condition22.VIOLATED)
    # tau = 100 >= 3 / 0.042 = 71.4 violates it (though 100 < 3 / 0.021: the 2 counts)
    assert check_condition_22(np.array([3.0, 3.0, 3.0]), np.array([100, 100, 100]),
                              delta)[0] == Condition22.VIOLATED
    # tau = 60 = 60 / (2 * 0.5) exactly (binary-exact): (22) is strict, so violated
    assert check_condition_22(np.array([60.0, 60.0, 60.0]), np.array([60, 60, 60]),
                              np.full(3, 0.5))[0] == Condition22.VIOLATED
    # delta_d = 1 m: 3 / 2 = 1.5 < 60 violates it too (only delta_d = 0 is special)
    assert check_condition_22(np.array([3.0, 3.0, 3.0]), np.array([60, 60, 60]),
                              np.ones(3)) == (Condition22.VIOLATED,) * 3
    # No disturbance on an axis: any tau converges.
    assert check_condition_22(np.array([1.0, 1, 1]), np.array([9, 9, 9]),
                              np.zeros(3)) == (Condition22.SATISFIED,) * 3


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_ideal_model_follows_reaching_law_and_stays_in_band(seed):
    """On eq. 6 with a bounded disturbance: s_{k+1} = s_bar_{k+1} + d_k - d_0 (eq. 20)."""
    rng = np.random.default_rng(seed)
    guidance = SmcGuidance(PAPER)
    model, bounds = guidance.model, guidance.bounds
    f_min, f_max = PAPER.disturbance_force_min, PAPER.disturbance_force_max
    waypoint = np.array([3.0, -2.0, 3.0])
    x = np.zeros(6)
    tau = PAPER.convergence_steps
    steps = int(tau.max()) + 100
    for k in range(steps):
        command = guidance.update(k, x[:3], x[3:], waypoint)
        force_d = rng.uniform(f_min, f_max)
        f_k = model.B @ force_d / PAPER.mass                   # eq. 11
        d_k = SIGMA.T @ f_k                                    # eq. 13
        x = model.step(x, command.control_input, f_k)
        s_next = sliding_variable(x, reference_state(waypoint))
        s_bar_next = reaching_reference(k + 1, 0, guidance.phases[0].s_0, tau)
        # 1e-12 m: a few ulps of the O(1) m quantities summed in eqs. 6 and 23.
        np.testing.assert_allclose(s_next, s_bar_next + d_k - bounds.d_0, rtol=0, atol=1e-12)
        if k + 1 >= tau.max():
            assert np.all(np.abs(s_next) <= bounds.delta_d + 1e-12)
    assert len(guidance.phases) == 1


def test_new_waypoint_starts_new_reaching_phase():
    guidance = SmcGuidance(PAPER)
    first = guidance.update(0, np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 3.0]))
    same = guidance.update(1, np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 3.0]))
    switched = guidance.update(2, np.array([0.1, 0.0, 2.7]), np.array([0.0, 0.0, 0.2]),
                               np.array([3.0, 0.0, 3.0]))
    assert first.new_phase is not None and same.new_phase is None
    assert switched.new_phase.k_start == 2
    np.testing.assert_allclose(switched.new_phase.s_0, [-2.9, 0.0, -0.1], atol=1e-15)
    np.testing.assert_allclose(switched.reaching_reference, switched.sliding_surface)
    guidance.restart()
    again = guidance.update(3, np.zeros(3), np.zeros(3), np.array([3.0, 0.0, 3.0]))
    assert again.new_phase.k_start == 3 and len(guidance.phases) == 3


@pytest.mark.parametrize('values, on_floats', [
    ({}, True), ({'control_input_limit': [0.8, 0.8, 0.0]}, True),
    # below 1 (rad, N): a bound of 0.5 is a limit, as much as one of 5 is
    ({'max_tilt': 0.5}, False), ({'thrust_min': 0.5}, False), ({'thrust_max': 0.5}, False)])
def test_the_single_law_runs_on_floats_exactly_when_no_tilt_or_thrust_limit_is_set(
        values, on_floats):
    # guidance_step_floats' contract: a GuidanceStep without those limits (the u bound is
    # applied on floats too), None with one of them (the numpy path then applies it).
    guidance = SmcGuidance(GuidanceConfig.from_params(values))
    x, x_ref = np.zeros(6), reference_state([0.0, 0.0, 3.0])
    step = guidance_step_floats(guidance, 0, x, x_ref, 0, sliding_variable(x, x_ref))
    assert (step is not None) is on_floats


def test_single_law_of_a_2_kg_vehicle_with_asymmetric_bounds_by_hand():
    # Eq. 23 with d_0 != 0 and eq. 5 with m = 2 kg, on the single law (floats). F^d_min =
    # [-0.1, -0.2, -0.3] N, F^d_max = [0.3, 0.2, 0.1] N: d_0 = sigma^T B (F_min + F_max) / 2m
    # = 0.105 [0.1, 0, -0.1] / 2 = [0.00525, 0, -0.00525] (eqs. 15-17). At rest at O towards
    # w1 = [0, 0, 3] at k = 0: s_0 = [0, 0, -3], s_bar_1 = 59/60 s_0 = [0, 0, -2.95], so
    # u = (s_bar_1 + w - d_0) / 0.105 = [-0.05, 0, (0.05 + 0.00525) / 0.105]; no limit, so
    # the applied u is u, and F_bar = m (u + [0, 0, g]).
    config = GuidanceConfig.from_params({'mass': 2.0,
                                         'disturbance_force_min': [-0.1, -0.2, -0.3],
                                         'disturbance_force_max': [0.3, 0.2, 0.1]})
    command = SmcGuidance(config).update(0, np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 3.0]))
    u = np.array([-0.05, 0.0, 0.05525 / 0.105])
    # 1e-12 (and 1e-15 m/s^2 for the zero): a handful of roundings of O(1) terms
    np.testing.assert_allclose(command.control_input, u, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(command.applied_control_input, u, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(command.force, 2.0 * (u + [0.0, 0.0, 9.81]), rtol=1e-12,
                               atol=1e-15)
    assert not command.limits.control_input


def test_model_and_bounds_are_frozen():
    model = DiscreteModel.zoh(0.1)
    bounds = DisturbanceBounds.from_forces(-np.ones(3), np.ones(3), 1.0, model)
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.sampling_time = 0.2
    with pytest.raises(dataclasses.FrozenInstanceError):
        bounds.d_0 = np.ones(3)


def test_guidance_records_are_frozen():
    # A reaching phase, a command and a step are records of what was computed at a tick:
    # whoever receives one (the node, the bag writer, the phase list) cannot change it.
    guidance = SmcGuidance(PAPER)
    command = guidance.update(0, np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 3.0]))
    x, x_ref = np.zeros(6), reference_state([0.0, 0.0, 3.0])
    step = guidance_step(guidance, 1, x, x_ref, 0, sliding_variable(x, x_ref))
    batch = SmcGuidanceBatch(PAPER, 1).update(0, np.zeros((1, 3)), np.zeros((1, 3)),
                                              np.array([[0.0, 0.0, 3.0]]))
    for record in (guidance.phases[0], command, step, batch):
        with pytest.raises(dataclasses.FrozenInstanceError):
            record.thrust = 0.0
