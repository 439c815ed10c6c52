"""
Path metrics on synthetic flights with known answers: cross-track error, path deviation, overshoot.

Waypoint detection and the settle rule.
"""

from __future__ import annotations

from mission_analysis import path_metrics as pm
from mission_analysis.metrics import compute_metrics, timing
import numpy as np
import pytest
from synthetic_flights import make_mission, make_record, polyline_path, tick_held_record


def test_straight_path_along_the_segment_has_zero_cross_track_error():
    mission = make_mission([[0.0, 0.0, 3.0]])
    record = make_record(mission, polyline_path([[0, 0, 0], [0, 0, 3]], 6.0))
    result = pm.cross_track(record)
    assert result['rms_m'] < 1e-15 and result['max_m'] < 1e-15      # 0 to rounding
    assert result['segments'][0]['states'] == len(record.position)


def test_path_offset_by_0_3_m_has_rms_and_max_0_3_m():
    mission = make_mission([[0.0, 0.0, 3.0]])
    path = polyline_path([[0, 0, 0], [0, 0, 3]], 6.0) + [0.0, 0.3, 0.0]
    result = pm.cross_track(make_record(mission, path))
    np.testing.assert_allclose([result['rms_m'], result['max_m']], 0.3, rtol=1e-12)
    np.testing.assert_allclose(result['segments'][0]['rms_m'], 0.3, rtol=1e-12)


def test_corner_cut_counts_against_the_new_segment_not_against_the_polyline():
    """
    Flown exactly along both segments: once w1 is detected.

    (0.5 m short of it) the states belong to the segment w1 -> w2, lambda = 0.5 m away at most; the
    polyline distance is 0.
    """
    mission = make_mission([[0.0, 0.0, 3.0], [3.0, 0.0, 3.0]])
    record = make_record(mission, polyline_path([[0, 0, 0], [0, 0, 3], [3, 0, 3]], 6.0))
    result = pm.cross_track(record)
    assert result['segments'][0]['max_m'] < 1e-15
    np.testing.assert_allclose(result['segments'][1]['max_m'], 0.5, atol=1e-12)
    deviation = pm.path_deviation(record)
    assert deviation['rms_m'] < 1e-15 and deviation['max_m'] < 1e-15


def test_distance_to_a_segment_clamps_at_its_ends():
    a, b = np.zeros(3), np.array([2.0, 0.0, 0.0])
    points = np.array([[1.0, 0.4, 0.0], [-0.3, 0.0, 0.4], [2.0, 0.0, 0.0], [2.6, 0.8, 0.0]])
    np.testing.assert_allclose(pm.distance_to_segment(points, a, b), [0.4, 0.5, 0.0, 1.0],
                               atol=1e-15)
    np.testing.assert_allclose(pm.distance_to_segment(points[:1], a, a), [np.hypot(1.0, 0.4)])


def overshoot_flight():
    """
    Return a flight that overshoots w1 by 0.25 m and w2 by 0.1 m.

    Along x at 1 m/s from 0 to 2.25 m (0.25 m past w1 = (2, 0, 0)), then to (2, 2, 0) and
    0.1 m past w2 = (2, 2, 0) along y, where it stays.
    """
    mission = make_mission([[2.0, 0.0, 0.0], [2.0, 2.0, 0.0]])
    leg_a = np.column_stack([np.arange(226) / 100.0, np.zeros(226), np.zeros(226)])
    i = np.arange(1, 201)
    leg_b = np.column_stack([2.25 - 0.25 * i / 200, 2.0 * i / 200, np.zeros(200)])
    i = np.arange(1, 11)
    leg_c = np.column_stack([np.full(10, 2.0), 2.0 + 0.1 * i / 10, np.zeros(10)])
    hold = np.tile(leg_c[-1], (25, 1))
    return make_record(mission, np.vstack([leg_a, leg_b, leg_c, hold]))


def test_detection_is_the_first_tick_inside_the_sphere_of_the_active_waypoint():
    record = overshoot_flight()
    ticks = pm.detection_ticks(record)
    # w1: x = 1.5 m at t = 1.5 s is exactly lambda = 0.5 m away (closed ball); w2: at 3.8 s.
    assert [record.tick_t_ns[t] for t in ticks] == [1_500_000_000, 3_800_000_000]
    assert record.active_index[ticks[0]] == 1 and record.active_index[ticks[0] - 1] == 0


def test_known_overshoot_is_measured_exactly():
    record = overshoot_flight()
    result = pm.overshoot(record, pm.detection_ticks(record))
    assert result[0]['overshoot_m'] == 0.25
    assert result[0]['window_s'] == [1.5, 3.79]
    np.testing.assert_allclose(result[1]['overshoot_m'], 0.1, rtol=1e-12)
    assert result[1]['window_s'][0] == 3.8


def test_no_overshoot_is_zero_and_an_undetected_waypoint_has_none():
    mission = make_mission([[0.0, 0.0, 3.0], [3.0, 0.0, 3.0]])
    record = make_record(mission, polyline_path([[0, 0, 0], [0, 0, 2.9]], 6.0))
    ticks = pm.detection_ticks(record)
    assert ticks[1] is None
    result = pm.overshoot(record, ticks)
    assert result[0]['overshoot_m'] == 0.0      # stopped 0.1 m short of w1: clipped at 0
    assert result[1]['overshoot_m'] is None


def rise_and_hover():
    """Up to w1 = (0, 0, 1) at 1 m/s (0.01 m per state), then at rest for 2 s."""
    mission = make_mission([[0.0, 0.0, 1.0]])
    z = np.concatenate([np.arange(101) / 100.0, np.ones(200)])
    velocity = np.zeros((301, 3))
    velocity[:100, 2] = 1.0
    positions = np.column_stack([np.zeros(301), np.zeros(301), z])
    return mission, positions, velocity


def test_settle_rule_completes_after_settle_time_at_rest_in_the_last_sphere():
    mission, positions, velocity = rise_and_hover()
    record = make_record(mission, positions, velocity)
    ticks = pm.detection_ticks(record)
    assert ticks == [5]                       # z = 0.5 m: on the sphere
    # at rest from tick 10; complete when more than ceil(1.0 s / 0.1 s) = 10 ticks settled
    assert pm.settle_completion_tick(record, ticks[-1]) == 20
    result = timing(record, ticks)
    assert result['mission_time_s'] == 2.0 and result['completion_source'] == 'settle rule'


def test_mission_status_wins_over_the_settle_rule_and_a_disagreement_is_reported():
    mission, positions, velocity = rise_and_hover()
    record = make_record(mission, positions, velocity, status_known=True,
                         status_complete_ns=2_500_000_000)
    metrics = compute_metrics(record)
    assert metrics['mission_time_s'] == 2.5
    assert metrics['completion_source'] == 'mission status'
    assert metrics['settle_rule_time_s'] == 2.0
    assert any('settle rule' in p for p in metrics['problems'])


def test_final_hover_error_is_the_distance_to_the_last_waypoint():
    mission, positions, velocity = rise_and_hover()
    positions[-1] = [0.03, 0.04, 1.0]
    assert pm.final_hover_error(make_record(mission, positions, velocity)) == pytest.approx(
        0.05, rel=1e-12)


def test_distance_to_a_segment_away_from_the_origin():
    # a = [1, 1, 0], b = [3, 1, 0]: [2, 1.4, 0] projects inside (0.4 m off), [0.7, 1, 0.4] falls
    # before a (|[-0.3, 0, 0.4]| = 0.5 m); a point segment at a is the distance to a.
    a, b = np.array([1.0, 1.0, 0.0]), np.array([3.0, 1.0, 0.0])
    points = np.array([[2.0, 1.4, 0.0], [0.7, 1.0, 0.4]])
    # 1e-15 m: O(1) m coordinates subtracted once
    np.testing.assert_allclose(pm.distance_to_segment(points, a, b), [0.4, 0.5], atol=1e-15)
    np.testing.assert_allclose(pm.distance_to_segment(points[:1], a, a), [np.hypot(1.0, 0.4)],
                               rtol=1e-15)


def test_along_track_beyond_a_unit_and_a_point_segment():
    # a -> b of length 1 along x: [1.5, 0.2, 0] is 0.5 m past b; a point segment has no
    # direction: 0.
    a, b = np.zeros(3), np.array([1.0, 0.0, 0.0])
    points = np.array([[1.5, 0.2, 0.0]])
    assert pm.along_track_beyond(points, a, b).tolist() == [0.5]
    assert pm.along_track_beyond(points, b, b).tolist() == [0.0]


def test_segments_and_waypoints_are_numbered_from_1():
    record = overshoot_flight()
    assert [s['segment'] for s in pm.cross_track(record)['segments']] == [1, 2]
    assert [o['waypoint'] for o in pm.overshoot(record, pm.detection_ticks(record))] == [1, 2]


def test_final_hover_error_is_to_the_last_of_two_waypoints():
    # overshoot_flight ends at [2, 2.1, 0]: 0.1 m from w2 = [2, 2, 0] (2.1 m from w1)
    assert pm.final_hover_error(overshoot_flight()) == pytest.approx(0.1, rel=1e-12)


def test_last_waypoint_is_detected_only_once_it_is_active():
    # Out and back from w2 = the start: w1 = [0, 0, 2], w2 = [0, 0, 0], 1 m/s. The first tick
    # lies inside w2's sphere while w1 is active: no detection of w2. z = 1.5 m (0.5 m from
    # w1) at 1.5 s detects w1; on the way down z = 0.5 m at 3.5 s detects w2 (both exact in
    # binary: 0.75 * 2 and 2 - 0.75 * 2).
    mission = make_mission([[0.0, 0.0, 2.0], [0.0, 0.0, 0.0]])
    record = make_record(mission, polyline_path([[0, 0, 0], [0, 0, 2], [0, 0, 0]], 2.0))
    assert [record.tick_t_ns[t] for t in pm.detection_ticks(record)] == [
        1_500_000_000, 3_500_000_000]


def settle_flight(odd_tick: list[float], odd_speed: float):
    """
    Return a two-waypoint flight that settles on w2 except for one odd tick.

    w1 = [0, 0, 1], w2 = [0, 0, 2] (lambda 0.5 m, settle below 0.1 m/s for 1 s: more than
    ceil(1.0 / 0.1) = 10 ticks). Tick 0 at the start, tick 1 at z = 0.5 m (on w1's sphere:
    detects w1), tick 2 at z = 2.5 m (on w2's sphere, 1.5 m from w1: detects w2), then on w2's
    sphere at 0.05 m/s up to tick 20, except tick 7 at ``odd_tick`` with ``odd_speed``.
    """
    mission = make_mission([[0.0, 0.0, 1.0], [0.0, 0.0, 2.0]])
    positions = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.5]] + [[0.0, 0.0, 2.5]] * 19
    speeds = [0.0, 1.0] + [0.05] * 19
    positions[7], speeds[7] = odd_tick, odd_speed
    record = tick_held_record(mission, positions, speeds)
    assert pm.detection_ticks(record) == [1, 2]
    return record


@pytest.mark.parametrize('odd_tick, odd_speed, complete', [
    # settled from the detection tick 2 (count 1) on: the count exceeds 10 at tick 12, the
    # sphere's surface counting as inside (closed ball, as eq. 19)
    ([0.0, 0.0, 2.5], 0.05, 12),
    # tick 7 exactly at settle_speed is not below it: reset, 11 more ticks from tick 8 -> 18
    ([0.0, 0.0, 2.5], 0.1, 18),
    # tick 7 slow but 0.6 m from w2, outside its sphere: reset -> 18
    ([0.0, 0.0, 2.6], 0.05, 18),
])
def test_settle_rule_counts_from_the_detection_tick_on_the_sphere(odd_tick, odd_speed, complete):
    record = settle_flight(odd_tick, odd_speed)
    assert pm.settle_completion_tick(record, 2) == complete


def test_states_before_the_first_tick_fly_segment_0():
    # States every 10 ms from 0 to 0.4 s, ticks at 50, 150, 250, 350 ms with the active index
    # after judging 0, 1, 1, 2: the 5 states before 50 ms on segment 0 (w_0 -> w_1); each
    # later state on the index of the latest tick at or before it (10, 10, 10, 6 states).
    mission = make_mission([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0]])
    record = make_record(mission, np.zeros((41, 3)),
                         tick_t_ns=np.array([50, 150, 250, 350]) * 1_000_000,
                         active_index=np.array([0, 1, 1, 2]))
    assert pm.segment_of_states(record).tolist() == [0] * 15 + [1] * 20 + [2] * 6


def test_states_before_a_later_first_tick_fly_that_tick_s_segment():
    # A record whose first tick (50 ms) already has w_3 active (index 2), as a bag that lost
    # the mission's first ticks: its 5 earlier states (0-40 ms) are on segment 2 too, not on
    # segment 0 (w_0 -> w_1, which that flight left long before); the 36 later ones on the
    # index of the latest tick at or before them.
    mission = make_mission([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0]])
    record = make_record(mission, np.zeros((41, 3)),
                         tick_t_ns=np.array([50, 150]) * 1_000_000,
                         active_index=np.array([2, 2]))
    assert pm.segment_of_states(record).tolist() == [2] * 41


def test_overshoot_window_runs_to_the_last_state():
    # Up through w1 = [0, 0, 1] at 1 m/s to z = 3 m, the last state (3 s): detected at z = 0.5 m
    # (0.5 s), the furthest point past w1 is the last state, 3 - 1 = 2 m.
    mission = make_mission([[0.0, 0.0, 1.0]])
    positions = np.column_stack([np.zeros(301), np.zeros(301), np.arange(301) / 100.0])
    record = make_record(mission, positions)
    result = pm.overshoot(record, pm.detection_ticks(record))
    assert result == [{'waypoint': 1, 'overshoot_m': 2.0, 'window_s': [0.5, 3.0]}]


def test_overshoot_window_starts_at_the_detection_state():
    # w1 = [1, 0, 0] from the start [0, 0, 0] (unit vector +x). States 0-9 at [2, 0.8, 0] (1 m
    # past w1 but 1.28 m away: tick 0 outside its sphere), state 10 = tick 1 at [1.25, 0, 0]
    # (inside: detection), states 11-30 at w1. Only the detection state is past w1 within the
    # window: 1.25 - 1 = 0.25 m; the states before the detection do not count.
    mission = make_mission([[1.0, 0.0, 0.0]])
    positions = np.zeros((31, 3))
    positions[:10] = [2.0, 0.8, 0.0]
    positions[10] = [1.25, 0.0, 0.0]
    positions[11:] = [1.0, 0.0, 0.0]
    record = make_record(mission, positions, np.zeros((31, 3)))
    ticks = pm.detection_ticks(record)
    assert ticks == [1]
    assert pm.overshoot(record, ticks) == [
        {'waypoint': 1, 'overshoot_m': 0.25, 'window_s': [0.1, 0.3]}]


def test_overshoot_of_a_mission_of_300_waypoints():
    # w_j = [j, 0, 0], j = 1..300, each tick at the active waypoint (detected on that tick),
    # then 0.5 m past w300 along +x for the last 10 states: every w_j < w300 has no overshoot
    # (its window holds only states at w_j), w300 0.5 m (300.5 - 300, exact).
    mission = make_mission([[j, 0.0, 0.0] for j in range(1, 301)])
    positions = np.repeat(mission.waypoints, 10, axis=0)
    positions = np.vstack([positions, [[300.5, 0.0, 0.0]]])
    positions[-10:] = [300.5, 0.0, 0.0]
    record = make_record(mission, positions, np.zeros((3001, 3)))
    ticks = pm.detection_ticks(record)
    assert ticks == list(range(300))
    result = pm.overshoot(record, ticks)
    assert [o['overshoot_m'] for o in result] == [0.0] * 299 + [0.5]
    assert result[-1]['window_s'] == [29.9, 30.0]


def test_the_manager_judges_what_it_read_the_path_metrics_the_true_path():
    """
    The guidance and the waypoint manager read the true state plus [0.25, 0.1, 0] m, at rest.

    Along x to w1 = [1, 0, 0] (lambda 0.5 m), one position per tick: true x = 0, 0.4, 0.8, 1,
    then at w1 for 12 more ticks. Read: tick 1 at [0.65, 0.1, 0] is 0.364 m from w1 (detected
    on tick 1, where the truth, 0.6 m away, is not); then 0.269 m, inside: settled from
    tick 1, complete on tick 11, the 11th settled tick (more than ceil(1.0 / 0.1) = 10; on the
    truth: detected on tick 2, complete on 12). The true path lies on the segment: no
    cross-track error, no hover error (read: 0.1 m off it and 0.269 m from w1).
    """
    mission = make_mission([[1.0, 0.0, 0.0]])
    tick_x = [0.0, 0.4, 0.8] + [1.0] * 13
    true_position = np.column_stack([tick_x, np.zeros(16), np.zeros(16)])
    record = tick_held_record(mission, true_position, np.zeros(16),
                              measured_position=true_position + [0.25, 0.1, 0.0])
    assert pm.detection_ticks(record) == [1]
    assert pm.settle_completion_tick(record, 1) == 11
    metrics = compute_metrics(record)
    assert metrics['cross_track']['max_m'] == 0.0 and metrics['path_deviation']['max_m'] == 0.0
    assert metrics['final_hover_error_m'] == 0.0
    assert metrics['final_position_m'] == [1.0, 0.0, 0.0]
