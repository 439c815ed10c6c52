"""Sliding-band, condition (22), tilt, limit and chattering metrics with known answers."""

from __future__ import annotations

from mission_analysis import control_metrics as cm
import numpy as np
import pytest
from quad_common.rotations import quat_multiply
from smc_guidance.thrust_attitude import CommandLimits
from synthetic_flights import make_mission, make_record, polyline_path

DELTA = np.array([0.02, 0.02, 0.01])


def test_band_violations_are_counted_exactly():
    s_bar = np.array([[1.0, 0.0, 0.3], [0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0],
                      [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    s = np.array([[1.0, 0.001, 0.3], [0.5, 0.05, 0.002], [0.01, -0.02, 0.0],
                  [-0.03, 0.0, -0.011], [0.02, 0.0, 0.01], [0.019, 0.0, 0.0]])
    result = cm.band_counts(s, s_bar, DELTA)
    # x: 4 ticks with s_bar = 0; |s| = 0.01, 0.03, 0.02 (on the band: inside), 0.019
    assert result['x'] == {'ticks': 4, 'inside': 3, 'outside': 1, 'fraction_inside': 0.75,
                           'max_ratio': pytest.approx(1.5)}
    # y: s_bar = 0 from the start (s_0 = 0): 6 ticks, one outside (0.05)
    assert result['y']['ticks'] == 6 and result['y']['outside'] == 1
    assert result['y']['max_ratio'] == pytest.approx(2.5)
    assert result['z']['ticks'] == 5 and result['z']['outside'] == 1
    assert result['z']['fraction_inside'] == 0.8


def test_band_without_settled_ticks_has_no_fraction():
    result = cm.band_counts(np.ones((3, 3)), np.ones((3, 3)), DELTA)
    assert result['x'] == {'ticks': 0, 'inside': 0, 'outside': 0, 'fraction_inside': None,
                           'max_ratio': None}


@pytest.mark.parametrize('s_0, tau, delta, expected', [
    ([0.0, 3.0, 0.5], [60, 60, 60], [0.021, 0.021, 0.021],
     ['not applicable', 'satisfied', 'violated']),     # 3 / 0.042 = 71.4; 0.5 / 0.042 = 11.9
    ([-3.0, 30.0, 1.0], [60, 60, 60], [0.021, 0.25, 0.0],
     ['satisfied', 'violated', 'satisfied']),           # 30 / 0.5 = 60: not < 60; delta 0
    ([2.0, 0.0, 0.0], [60, 60, 60], [1.0, 1.0, 1.0],
     ['violated', 'not applicable', 'not applicable']),  # 2 / 2 = 1: 60 not < 1
])
def test_condition_22_verdicts(s_0, tau, delta, expected):
    assert cm.condition_22(np.array(s_0), np.array(tau), np.array(delta)) == expected


def test_condition_22_per_segment_uses_s_at_each_phase_start():
    mission = make_mission([[0.0, 0.0, 3.0], [3.0, 0.0, 3.0]])
    record = make_record(mission, polyline_path([[0, 0, 0], [0, 0, 3], [3, 0, 3]], 6.0))
    s = np.zeros((len(record.tick_t_ns), 3))
    switch = int(np.flatnonzero(np.diff(record.active_index))[0]) + 1
    s[0] = [0.0, 0.0, -3.0]
    s[switch] = [-3.0, 0.01, -0.5]
    record.sliding_surface = s
    result = cm.condition_22_per_segment(record)
    assert [c['k_start'] for c in result] == [0, switch]
    assert result[0]['verdict'] == ['not applicable', 'not applicable', 'satisfied']
    assert result[1]['verdict'] == ['satisfied', 'violated', 'violated']
    np.testing.assert_allclose(result[1]['bound_samples'],
                               [3.0 / 0.042, 0.01 / 0.042, 0.5 / 0.0315])


def quaternion(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.concatenate([np.sin(angle / 2) * axis, [np.cos(angle / 2)]])


def test_tilt_of_known_quaternions():
    yaw = quaternion([0, 0, 1], 1.2)
    roll = quaternion([1, 0, 0], np.radians(30))
    yaw_then_roll = quat_multiply(yaw, roll)       # body z = R_yaw R_roll e_z: 30 deg
    tilt = cm.tilt_rad(np.array([[0, 0, 0, 1.0], yaw, roll, quaternion([0, 1, 0], np.pi),
                                 yaw_then_roll]))
    np.testing.assert_allclose(np.degrees(tilt), [0.0, 0.0, 30.0, 180.0, 30.0], atol=1e-12)


def test_total_variation_of_a_known_sequence():
    u = np.array([[0.0, 0.0, 0.0], [1.0, -1.0, 2.0], [0.5, 0.0, 2.0]])
    np.testing.assert_allclose(cm.total_variation(u), [1.5, 2.0, 2.0])
    np.testing.assert_allclose(cm.total_variation(u, np.array([0, 0, 1])), [1.0, 1.0, 2.0])


def limited_record(mission, u, u_applied):
    n = len(u)
    positions = np.zeros((10 * (n - 1) + 1, 3))
    return make_record(mission, positions, control_input=np.asarray(u, dtype=float),
                       applied_control_input=np.asarray(u_applied, dtype=float),
                       active_index=np.zeros(n, dtype=int))


def test_limit_fraction_on_a_known_clipping():
    mission = make_mission([[0.0, 0.0, 1.0]], control_input_limit=np.array([0.5, 0.0, 0.0]))
    u = np.array([[0.2, 0.1, 0.0], [0.7, 3.0, 0.0], [-0.9, 0.0, 1.0], [0.5, 0.0, 0.0]])
    applied = u.copy()
    applied[:, 0] = np.clip(u[:, 0], -0.5, 0.5)
    record = limited_record(mission, u, applied)
    result = cm.limit_usage(u, applied, record)
    assert result['any'] == {'ticks': 2, 'fraction': 0.5, 'seconds': pytest.approx(0.2)}
    assert result['u_bound_x']['ticks'] == 2 and result['u_bound']['ticks'] == 2
    assert 'u_bound_y' not in result and 'tilt' not in result
    assert result['configured']['control_input_limit_m_s2'] == [0.5, None, None]


def test_limit_attribution_agrees_with_the_guidance_limiter():
    """
    Random commands through the guidance's own limiter.

    Every limit's tick count equals the limiter's flags.
    """
    limit = np.array([1.0, 0.8, 1.5])
    mission = make_mission([[0.0, 0.0, 1.0]], control_input_limit=limit, max_tilt=0.08,
                           thrust_min=9.0, thrust_max=11.0)
    limiter = CommandLimits(limit, 0.08, 9.0, 11.0)
    rng = np.random.default_rng(7)
    u = rng.normal(0.0, 1.0, (400, 3))
    applied, flags = [], []
    for row in u:
        ua, _, f = limiter.apply(row, mission.mass, mission.gravity)
        applied.append(ua)
        flags.append([f.control_input, f.tilt, f.thrust])
    flags = np.array(flags)
    result = cm.limit_usage(u, np.array(applied), limited_record(mission, u, applied))
    assert result['u_bound']['ticks'] == flags[:, 0].sum() > 0
    assert result['tilt']['ticks'] == flags[:, 1].sum() > 0
    assert result['thrust']['ticks'] == flags[:, 2].sum() > 0
    assert result['any']['ticks'] == flags.any(axis=1).sum()


def test_no_limits_configured_reports_none_at_a_limit():
    mission = make_mission([[0.0, 0.0, 1.0]])
    u = np.array([[0.1, 0.0, 0.0], [0.0, 0.2, 0.0]])
    result = cm.limit_usage(u, u + 1e-14, limited_record(mission, u, u + 1e-14))
    assert result['any']['ticks'] == 0 and set(result) == {'configured', 'any'}


def test_chattering_of_a_known_alternating_command():
    # 2.1 s at rest, 22 ticks (0 .. 2.1 s), one reaching phase: u_x = +1, -1, +1, ... m/s^2 has
    # 21 steps of 2 m/s^2, total variation 42 m/s^2 over 2.1 s = 20 m/s^3, all within the phase;
    # u_y = u_z = 0 and the applied u is 0 throughout.
    mission = make_mission([[0.0, 0.0, 3.0]])
    u = np.zeros((22, 3))
    u[:, 0] = np.where(np.arange(22) % 2 == 0, 1.0, -1.0)
    result = cm.chattering(make_record(mission, np.zeros((211, 3)), control_input=u))
    assert result['u']['x'] == {'total_m_s2': 42.0, 'per_second_m_s3': 20.0,
                                'within_phases_m_s2': 42.0,
                                'within_phases_per_second_m_s3': 20.0}
    assert result['u']['y']['total_m_s2'] == 0.0 and result['u']['z']['per_second_m_s3'] == 0.0
    assert result['u_applied']['x']['total_m_s2'] == 0.0


def test_sliding_band_over_the_flight_and_per_reaching_phase():
    # 6 ticks, w1 active on ticks 0-2 (segment 1), w2 on 3-5 (segment 2); delta_d = DELTA.
    # x: s_bar = 0 on ticks 1, 2, 4, 5 with |s| = 0.01, 0.03, 0.02, 0: 3 of 4 inside (0.02 on
    # the band counts), largest 0.03 / 0.02; y: |s| = 0.03 on tick 1 and 0.01 on tick 5;
    # z: |s| = 0.04 on tick 3.
    mission = make_mission([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]], delta_d=DELTA)
    s_bar = np.zeros((6, 3))
    s_bar[[0, 3], 0] = [1.0, 0.5]
    s = np.array([[1.0, 0.0, 0.0], [0.01, 0.03, 0.0], [-0.03, 0.0, 0.0], [0.5, 0.0, 0.04],
                  [0.02, 0.0, 0.0], [0.0, -0.01, 0.0]])
    record = make_record(mission, np.zeros((51, 3)), active_index=np.array([0, 0, 0, 1, 1, 1]),
                         sliding_surface=s, reaching_reference=s_bar)
    result = cm.sliding_band(record)

    def counts(ticks, inside, ratio):
        return {'ticks': ticks, 'inside': inside, 'outside': ticks - inside,
                'fraction_inside': pytest.approx(inside / ticks),
                'max_ratio': pytest.approx(ratio)}

    assert {a: result[a] for a in 'xyz'} == {
        'x': counts(4, 3, 1.5), 'y': counts(6, 5, 1.5), 'z': counts(6, 5, 4.0)}
    assert result['phases'] == [
        {'segment': 1, 'x': counts(2, 1, 1.5), 'y': counts(3, 2, 1.5), 'z': counts(3, 3, 0.0)},
        {'segment': 2, 'x': counts(2, 2, 1.0), 'y': counts(3, 3, 0.5), 'z': counts(3, 2, 4.0)}]


def test_band_of_an_axis_without_disturbance_width_has_no_ratio():
    # delta_d^y = 0 (F_min = F_max on y): only s^y = 0 is inside, and no ratio
    s = np.array([[0.0, 0.0, 0.0], [0.01, 0.001, 0.0]])
    result = cm.band_counts(s, np.zeros((2, 3)), np.array([0.02, 0.0, 0.01]))
    assert result['y'] == {'ticks': 2, 'inside': 1, 'outside': 1, 'fraction_inside': 0.5,
                           'max_ratio': None}
    assert result['x']['max_ratio'] == pytest.approx(0.5)


def test_condition_22_per_segment_reports_each_phase():
    # delta_d = [0.25, 0, 0.125] m, tau = [3, 60, 3], ticks from k = 100 (10 s), w1 active on
    # ticks 0-1, w2 on 2-3. Phase 1: s_0 = [0, 0, -1]: bound |s_0| / (2 delta_d) = [0, none,
    # 4]: x, y not applicable (s_0 = 0), z 3 < 4 satisfied. Phase 2: s_0 = [-1, 0.5, 0]:
    # [2, none, 0]: x 3 < 2 violated, y satisfied (delta_d = 0), z not applicable.
    mission = make_mission([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]],
                           delta_d=np.array([0.25, 0.0, 0.125]),
                           convergence_steps=np.array([3, 60, 3]))
    s = np.zeros((4, 3))
    s[0], s[2] = [0.0, 0.0, -1.0], [-1.0, 0.5, 0.0]
    record = make_record(mission, np.zeros((31, 3)), start_ns=10_000_000_000,
                         active_index=np.array([0, 0, 1, 1]), sliding_surface=s,
                         active_waypoint=mission.waypoints[[0, 0, 1, 1]])
    assert cm.condition_22_per_segment(record) == [
        {'segment': 1, 'waypoint_m': [0.0, 0.0, 1.0], 'k_start': 100, 's_0_m': [0.0, 0.0, -1.0],
         'tau': [3, 60, 3], 'bound_samples': [0.0, None, 4.0],
         'verdict': ['not applicable', 'not applicable', 'satisfied']},
        {'segment': 2, 'waypoint_m': [1.0, 0.0, 1.0], 'k_start': 102, 's_0_m': [-1.0, 0.5, 0.0],
         'tau': [3, 60, 3], 'bound_samples': [2.0, None, 0.0],
         'verdict': ['violated', 'satisfied', 'not applicable']}]


def test_limits_below_one_are_configured_and_attributed():
    # a 50 g vehicle: |u| bounds 0.5 and 0.75 m/s^2 on x and y, tilt 0.5 rad (28.6479 deg),
    # thrust 0.25..0.75 N. Tick 1: u_z = 8 limited to 5.19 m/s^2, F = 0.05 (5.19 + 9.81) =
    # 0.75 N, vertical: at thrust_max, not at the tilt bound, no u bound on z.
    mission = make_mission([[0.0, 0.0, 1.0]], mass=0.05,
                           control_input_limit=np.array([0.5, 0.75, 0.0]), max_tilt=0.5,
                           thrust_min=0.25, thrust_max=0.75)
    u = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 8.0]])
    applied = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 5.19]])
    result = cm.limit_usage(u, applied, limited_record(mission, u, applied))
    assert result['configured'] == {'control_input_limit_m_s2': [0.5, 0.75, None],
                                    'max_tilt_deg': pytest.approx(28.6479, abs=1e-4),  # 4 dp
                                    'thrust_min_n': 0.25, 'thrust_max_n': 0.75}
    assert [result[k]['ticks'] for k in ('u_bound', 'tilt', 'thrust', 'any')] == [0, 0, 1, 1]


@pytest.mark.parametrize('bounds, u_z, applied_z', [
    # only thrust_min = 0.25 N on the 50 g vehicle: u_z = -6 raised to 0.25 / 0.05 - 9.81 =
    # -4.81 m/s^2, |F| = 0.25 N
    ({'thrust_min': 0.25}, -6.0, -4.81),
    # only thrust_max = 0.75 N: u_z = 8 lowered to 0.75 / 0.05 - 9.81 = 5.19 m/s^2
    ({'thrust_max': 0.75}, 8.0, 5.19),
])
def test_a_single_thrust_bound_below_one_newton_is_attributed(bounds, u_z, applied_z):
    mission = make_mission([[0.0, 0.0, 1.0]], mass=0.05, **bounds)
    u, applied = np.array([[0.0, 0.0, u_z]]), np.array([[0.0, 0.0, applied_z]])
    result = cm.limit_usage(u, applied, limited_record(mission, u, applied))
    assert result['thrust'] == {'ticks': 1, 'fraction': 1.0, 'seconds': pytest.approx(0.1)}
    configured = result['configured']
    assert [configured['thrust_min_n'], configured['thrust_max_n']] == [
        bounds.get('thrust_min'), bounds.get('thrust_max')]


def test_zero_thrust_is_not_at_an_unset_thrust_bound():
    # thrust_max 20 N only; u_z = -12 clipped to -9.81 m/s^2 by its bound: F = 1 kg (-9.81 +
    # 9.81) = 0 N, which no configured thrust bound is (thrust_min 0 means none)
    mission = make_mission([[0.0, 0.0, 1.0]], control_input_limit=np.array([0.0, 0.0, 9.81]),
                           thrust_max=20.0)
    u, applied = np.array([[0.0, 0.0, -12.0]]), np.array([[0.0, 0.0, -9.81]])
    result = cm.limit_usage(u, applied, limited_record(mission, u, applied))
    assert [result[k]['ticks'] for k in ('u_bound_z', 'thrust', 'any')] == [1, 0, 1]


def test_no_limits_configured_are_all_none():
    # and an empty command history: no tick, no fraction
    mission = make_mission([[0.0, 0.0, 1.0]])
    u = np.zeros((0, 3))
    result = cm.limit_usage(u, u, limited_record(mission, np.zeros((1, 3)), np.zeros((1, 3))))
    assert result == {'configured': {'control_input_limit_m_s2': [None, None, None],
                                     'max_tilt_deg': None, 'thrust_min_n': None,
                                     'thrust_max_n': None},
                      'any': {'ticks': 0, 'fraction': None, 'seconds': 0.0}}


def test_chattering_with_a_switch_and_a_limited_command():
    # 6 ticks from 10 s (span 0.5 s), w1 active on ticks 0-1, w2 on 2-5. u_x = 0, 1, -1, 0.5,
    # 0.5, 0: steps 1, 2, 1.5, 0, 0.5 -> 5 m/s^2, 10 m/s^3; without the step 1 -> 2 across the
    # switch 3 m/s^2, 6 m/s^3. Applied u_x = 0, 0.5, -0.5, 0.5, 0.5, 0: steps 0.5, 1, 1, 0,
    # 0.5 -> 3 (6 per s), within the phases 2 (4 per s).
    mission = make_mission([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]])
    u, applied = np.zeros((6, 3)), np.zeros((6, 3))
    u[:, 0] = [0.0, 1.0, -1.0, 0.5, 0.5, 0.0]
    applied[:, 0] = [0.0, 0.5, -0.5, 0.5, 0.5, 0.0]
    record = make_record(mission, np.zeros((51, 3)), start_ns=10_000_000_000,
                         active_index=np.array([0, 0, 1, 1, 1, 1]), control_input=u,
                         applied_control_input=applied)
    result = cm.chattering(record)
    assert result['u']['x'] == {'total_m_s2': 5.0, 'per_second_m_s3': 10.0,
                                'within_phases_m_s2': 3.0, 'within_phases_per_second_m_s3': 6.0}
    assert result['u_applied']['x'] == {'total_m_s2': 3.0, 'per_second_m_s3': 6.0,
                                        'within_phases_m_s2': 2.0,
                                        'within_phases_per_second_m_s3': 4.0}


def test_chattering_of_no_one_and_two_ticks():
    # two ticks 0.1 s apart: one step of 1 m/s^2, 10 m/s^3; one tick or none: no span, no rate
    mission = make_mission([[0.0, 0.0, 1.0]])
    u = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    two = cm.chattering(make_record(mission, np.zeros((11, 3)), start_ns=10_000_000_000,
                                    control_input=u))
    assert two['u']['x']['per_second_m_s3'] == 10.0
    one = cm.chattering(make_record(mission, np.zeros((1, 3)), start_ns=10_000_000_000,
                                    control_input=u[:1]))
    assert one['u']['x'] == {'total_m_s2': 0.0, 'per_second_m_s3': None,
                             'within_phases_m_s2': 0.0, 'within_phases_per_second_m_s3': None}
    none = cm.chattering(make_record(mission, np.zeros((1, 3)), tick_t_ns=np.zeros(0, np.int64),
                                     active_index=np.zeros(0, int), control_input=u[:0],
                                     applied_control_input=u[:0]))
    assert none['u']['x'] == one['u']['x']


def test_a_negative_reaching_reference_is_not_settled():
    # s_0 < 0: s_bar = (tau + k_start - k) / tau s_0 is negative until it reaches 0 (eq. 21);
    # only the tick with s_bar^x = 0 counts on x
    s_bar = np.array([[-0.5, 0.0, 0.0], [0.0, 0.0, 0.0]])
    result = cm.band_counts(np.array([[-0.5, 0.0, 0.0], [0.01, 0.0, 0.0]]), s_bar, DELTA)
    assert result['x'] == {'ticks': 1, 'inside': 1, 'outside': 0, 'fraction_inside': 1.0,
                           'max_ratio': pytest.approx(0.5)}


@pytest.mark.parametrize('excess, at_bound', [(5e-10, True), (2e-9, False)])
def test_thrust_bound_tolerance_is_relative(excess, at_bound):
    # thrust_max 20 N, |F| = 1 kg |u_applied + g| = 20 (1 + excess) N: within 1e-9 relative
    # (2e-8 N) it sits at the bound, beyond it does not (the command changed on x)
    mission = make_mission([[0.0, 0.0, 1.0]], thrust_max=20.0)
    applied = np.array([[0.0, 0.0, 20.0 * (1.0 + excess) - 9.81]])
    u = applied + [1.0, 0.0, 0.0]
    result = cm.limit_usage(u, applied, limited_record(mission, u, applied))
    assert result['thrust']['ticks'] == int(at_bound)


def noisy_hover_record():
    """
    Four ticks at w1 = [0, 0, 1], all on the surface (s_bar = 0); the guidance read noise.

    True errors r - w1 and velocities at the ticks: [0.01, 0, 0.005] at rest; [0.015, 0.01,
    -0.004] with v^x = 0.01; [0, -0.03, 0.002] with v^z = 0.009; [0.005, 0, 0] at rest, so the
    true s (eq. 12, e + v) is [0.01, 0, 0.005], [0.025, 0.01, -0.004], [0, -0.03, 0.011],
    [0.005, 0, 0]. The position noise [0.02, 0, 0], [-0.01, 0, 0], [0, 0.02, -0.004], 0 and
    the velocity noise 0, [0, 0, 0.01], 0, 0 make the guidance's s [0.03, 0, 0.005], [0.015,
    0.01, 0.006], [0, -0.01, 0.007], [0.005, 0, 0].
    """
    mission = make_mission([[0.0, 0.0, 1.0]], delta_d=DELTA)
    w = np.array([0.0, 0.0, 1.0])
    true_position = w + np.array([[0.01, 0.0, 0.005], [0.015, 0.01, -0.004],
                                  [0.0, -0.03, 0.002], [0.005, 0.0, 0.0]])
    true_velocity = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.0, 0.009],
                              [0.0, 0.0, 0.0]])
    position_noise = np.array([[0.02, 0.0, 0.0], [-0.01, 0.0, 0.0], [0.0, 0.02, -0.004],
                               [0.0, 0.0, 0.0]])
    velocity_noise = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.01], [0.0, 0.0, 0.0],
                               [0.0, 0.0, 0.0]])
    guidance_s = np.array([[0.03, 0.0, 0.005], [0.015, 0.01, 0.006], [0.0, -0.01, 0.007],
                           [0.005, 0.0, 0.0]])
    return make_record(mission, np.repeat(true_position, 10, axis=0)[:-9],
                       true_position=true_position, true_velocity=true_velocity,
                       measured_position=true_position + position_noise,
                       measured_velocity=true_velocity + velocity_noise,
                       sliding_surface=guidance_s)


def test_the_band_of_the_guidance_s_and_of_the_true_s_with_noise_by_hand():
    record = noisy_hover_record()
    np.testing.assert_allclose(cm.true_sliding_surface(record), [
        [0.01, 0.0, 0.005], [0.025, 0.01, -0.004], [0.0, -0.03, 0.011], [0.005, 0.0, 0.0]],
        rtol=0, atol=1e-15)   # a subtraction and a sum of numbers near 1: rounding only
    measured = cm.sliding_band(record)
    true = cm.sliding_band(record, cm.true_sliding_surface(record))
    fraction = {a: (measured[a]['fraction_inside'], true[a]['fraction_inside']) for a in 'xyz'}
    # delta_d = [0.02, 0.02, 0.01]: x 0.03 out (guidance), 0.025 out (true); y only the true
    # -0.03 out; z only the true 0.011 out
    assert fraction == {'x': (0.75, 0.75), 'y': (1.0, 0.75), 'z': (1.0, 0.75)}
    ratios = [(measured[a]['max_ratio'], true[a]['max_ratio']) for a in 'xyz']
    np.testing.assert_allclose(ratios, [(1.5, 1.25), (0.5, 1.5), (0.7, 1.1)], rtol=1e-12)
    assert true['phases'][0]['y']['outside'] == 1 and measured['phases'][0]['y']['outside'] == 0
