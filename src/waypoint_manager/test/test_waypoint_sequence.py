"""The detection-sphere rule (eq. 19), hover at w_q, completion, and mission validation."""

import dataclasses
import math

import numpy as np
import pytest
from quad_common.params import ConfigError
from waypoint_manager.waypoint_sequence import (in_detection_sphere, is_slow, WaypointConfig,
                                                WaypointSequencer, WaypointSequencerBatch)

STILL = np.zeros(3)


def sequencer(points, radius=0.5, settle_time=0.3):
    return WaypointSequencer(WaypointConfig.from_params({
        'waypoints': [c for p in points for c in p], 'detection_radius': radius,
        'settle_time': settle_time}))


def test_paper_mission_is_the_default():
    config = WaypointConfig.from_params({})
    np.testing.assert_array_equal(config.waypoints, [[0, 0, 3], [3, 0, 3], [3, 3, 3],
                                                     [6, 3, 3], [6, 3, 0]])
    assert config.detection_radius == 0.5
    assert (config.settle_speed, config.settle_time) == (0.1, 1.0)   # ours (README)


def test_switches_on_entering_the_sphere_and_records_k_j():
    seq = sequencer([[0, 0, 3], [3, 0, 3]])
    assert not seq.judge(0, np.array([0.0, 0.0, 2.4]), STILL)  # 0.6 m away
    assert seq.active_index == 0
    assert seq.judge(7, np.array([0.0, 0.3, 2.6]), STILL)      # 0.5 m (0.4999999999999999)
    assert seq.active_index == 1 and seq.detection_ticks == [7]
    np.testing.assert_array_equal(seq.active_waypoint, [3, 0, 3])


@pytest.mark.parametrize('offset', [[0.5, 0.0, 0.0], [0.0, -0.5, 0.0], [0.0, 0.0, 0.5]])
def test_a_point_exactly_lambda_away_is_detected_eq_19_closed_ball(offset):
    # 3.0 + 0.5 and 3.0 - 0.5 are exact in binary, and so is sqrt(0.5**2) = 0.5 = lambda:
    # the point lies on the sphere itself, which the closed ball of eq. 19 includes.
    waypoint = np.array([3.0, 3.0, 3.0])
    on_sphere = waypoint + np.array(offset)
    assert float(np.linalg.norm(on_sphere - waypoint)) == 0.5
    assert in_detection_sphere(on_sphere, waypoint, 0.5)
    just_outside = np.nextafter(on_sphere, waypoint + 2.0 * np.array(offset))
    assert not in_detection_sphere(just_outside, waypoint, 0.5)
    seq = sequencer([waypoint, [6.0, 3.0, 3.0]])
    assert seq.judge(4, on_sphere, STILL) and seq.detection_ticks == [4]
    batch = WaypointSequencerBatch(seq.config, 2)
    detected = batch.judge(4, np.vstack([on_sphere, just_outside]), np.zeros((2, 3)))
    np.testing.assert_array_equal(detected, [True, False])


def test_one_switch_per_tick_even_when_spheres_overlap():
    seq = sequencer([[0, 0, 1], [0, 0, 1.2], [5, 5, 5]])
    position = np.array([0.0, 0.0, 1.1])
    assert seq.judge(0, position, STILL) and seq.active_index == 1
    assert seq.judge(1, position, STILL) and seq.active_index == 2
    assert seq.detection_ticks == [0, 1]


def test_last_waypoint_stays_active_and_completion_needs_settling():
    seq = sequencer([[0, 0, 1], [1, 0, 1]], settle_time=0.3)  # 0.3 s = 3 intervals of T
    seq.judge(0, np.array([0.0, 0.0, 1.0]), STILL)
    assert seq.judge(1, np.array([1.0, 0.0, 1.2]), np.array([0.5, 0, 0]))  # w_q detected, fast
    assert seq.active_index == 1 and not seq.complete
    for k in range(2, 5):
        seq.judge(k, np.array([1.0, 0.0, 1.0]), STILL)
        assert not seq.complete
    seq.judge(5, np.array([1.0, 0.0, 1.0]), STILL)  # slow at ticks 2..5: 0.3 s settled
    assert seq.complete and seq.complete_tick == 5
    assert seq.active_index == 1 and seq.detection_ticks == [0, 1]


def test_leaving_the_last_sphere_resets_settling():
    seq = sequencer([[0, 0, 1]], settle_time=0.2)
    seq.judge(0, np.array([0.0, 0.0, 1.0]), STILL)
    seq.judge(1, np.array([0.0, 0.0, 1.0]), STILL)
    seq.judge(2, np.array([0.0, 0.0, 2.0]), STILL)  # outside: the count restarts
    seq.judge(3, np.array([0.0, 0.0, 1.0]), STILL)
    seq.judge(4, np.array([0.0, 0.0, 1.0]), STILL)
    assert not seq.complete
    seq.judge(5, np.array([0.0, 0.0, 1.0]), STILL)
    assert seq.complete_tick == 5


@pytest.mark.parametrize('values, fragment', [
    ({'waypoints': []}, 'waypoints: expected a non-empty list'),
    ({'waypoints': [0.0, 0.0]}, 'whose length is a multiple of 3'),
    ({'waypoints': [0.0, 0.0, 1.0, 0.0]}, 'whose length is a multiple of 3'),
    ({'waypoints': [0.0, 0.0, math.nan]}, 'waypoints: expected'),
    ({'waypoints': [0.0, 0.0, 1.0, math.inf, 0.0, 1.0]}, 'waypoints: expected'),
    ({'waypoints': [0.0, 0.0, 1.0, 0.0, 0.0, 1.0]},
     'expected no two consecutive equal waypoints, got w1 = w2 = [0.0, 0.0, 1.0]'),
    ({'waypoints': [1.0, 0.0, 1.0, 0.0, 0.0, 1.0, -0.0, 0.0, 1.0]},
     'expected no two consecutive equal waypoints, got w2 = w3 = [-0.0, 0.0, 1.0]'),
    ({'waypoints': [0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0]},
     'got w1 = w2 = [0.0, 0.0, 1.0]'),                                   # the first repeat
    ({'waypoints': [[0.0, 0.0, 1.0]]}, 'waypoints: expected'),
    ({'waypoints': None}, 'waypoints: expected a non-empty list of finite numbers whose length '
                          'is a multiple of 3 (m), got nothing'),
    ({'detection_radius': 0.0}, 'detection_radius: expected a finite number > 0'),
    ({'detection_radius': -0.5}, 'detection_radius: expected'),
    ({'detection_radius': math.nan}, 'detection_radius: expected'),
    ({'detection_radius': math.inf}, 'detection_radius: expected'),
    ({'detection_radius': 10000.5}, 'detection_radius: expected'),      # above 1e4 m
    ({'settle_speed': 0.0}, 'settle_speed: expected a finite number > 0'),
    ({'settle_time': -0.5}, 'settle_time: expected'),
    ({'sampling_time': 0.0}, 'sampling_time: expected'),
    ({'sampling_time': -0.1}, 'sampling_time: expected'),
    ({'waypoints': 'w1'}, 'waypoints: expected'),
])
def test_invalid_mission(values, fragment):
    with pytest.raises(ConfigError) as err:
        WaypointConfig.from_params(values)
    name = next(iter(values))
    assert str(err.value).startswith(f'waypoint_manager_node.{name}: expected ')
    assert fragment in str(err.value) and '\n' not in str(err.value)


@pytest.mark.parametrize('points', [[[1.0, 2.0, 3.0]],                       # one waypoint
                                    [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 0.0, 1.0]]])
def test_single_waypoint_and_revisits_are_valid_missions(points):
    config = WaypointConfig.from_params({'waypoints': [c for p in points for c in p]})
    np.testing.assert_array_equal(config.waypoints, points)


def test_config_is_frozen_and_the_largest_radius_is_valid():
    config = WaypointConfig.from_params({'detection_radius': 1.0e4})
    assert config.detection_radius == 1.0e4
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.detection_radius = 1.0


def fly(points, path, velocity=STILL, **values):
    """
    Return a single sequencer and a one-row batch fed the same ``path``.

    (a position per tick).
    """
    config = WaypointConfig.from_params({'waypoints': [c for p in points for c in p], **values})
    single, batch = WaypointSequencer(config), WaypointSequencerBatch(config, 1)
    for k, position in enumerate(path):
        detected = single.judge(k, np.array(position, dtype=float), velocity)
        assert batch.judge(k, np.array([position], dtype=float), velocity[None]) == [detected]
    return single, batch


def test_batch_starts_with_nothing_detected_and_incomplete():
    single, batch = fly([[0, 0, 1], [1, 0, 1]], [[0.0, 0.0, 3.0]])    # 2 m away
    np.testing.assert_array_equal(batch.detection_ticks, [[-1, -1]])   # -1: not yet
    np.testing.assert_array_equal(batch.complete_tick, [-1])
    np.testing.assert_array_equal(batch.complete, [False])
    assert single.detection_ticks == [] and single.complete_tick is None


def test_settling_counts_from_the_detection_of_w_q_even_in_overlapping_spheres():
    # [0, 0, 1.1] lies in both spheres: w1 detected at tick 0, w2 at tick 1 (one switch per
    # tick); settled at ticks 1, 2, 3, 4: 4 > 3 ticks needed (0.3 s / 0.1 s) at tick 4.
    path = [[0.0, 0.0, 1.1]] * 6
    for ticks in (3, 4):                   # ticks 0-2, 0-3: not yet
        single, batch = fly([[0, 0, 1], [0, 0, 1.2]], path[:ticks], settle_time=0.3)
        assert not single.complete and not batch.complete[0]
    single, batch = fly([[0, 0, 1], [0, 0, 1.2]], path, settle_time=0.3)
    assert single.detection_ticks == [0, 1] and single.complete_tick == 4
    np.testing.assert_array_equal(batch.detection_ticks, [[0, 1]])
    np.testing.assert_array_equal(batch.complete_tick, [4])


def test_batch_leaving_the_last_sphere_resets_settling():
    # as the single test above: settled at 0, 1; outside at 2; settled at 3, 4, 5: complete at 5
    path = [[0.0, 0.0, 1.0]] * 2 + [[0.0, 0.0, 2.0]] + [[0.0, 0.0, 1.0]] * 3
    single, batch = fly([[0, 0, 1]], path, settle_time=0.2)
    assert single.complete_tick == 5
    np.testing.assert_array_equal(batch.complete_tick, [5])


@pytest.mark.parametrize('settle_time, complete_tick', [(0.3, 3), (0.0, 0)])
def test_starting_settled_on_the_only_waypoint(settle_time, complete_tick):
    # settled from tick 0 on: 3 ticks needed -> complete when 4 > 3, at tick 3; 0 needed ->
    # at tick 0, and the first completion stays the one recorded
    single, batch = fly([[1, 2, 3]], [[1.0, 2.0, 3.0]] * 6, settle_time=settle_time)
    assert single.complete_tick == complete_tick
    np.testing.assert_array_equal(batch.complete_tick, [complete_tick])
    np.testing.assert_array_equal(batch.complete, [True])


@pytest.mark.parametrize('speed, slow', [(0.5, False), (0.25, True)])
def test_settled_means_strictly_slower_than_settle_speed(speed, slow):
    velocity = np.array([0.0, speed, 0.0])            # |v| exact in binary
    assert bool(is_slow(velocity, 0.5)) is slow
    single, batch = fly([[1, 2, 3]], [[1.0, 2.0, 3.0]] * 2, velocity, settle_time=0.0,
                        settle_speed=0.5)
    assert single.complete is slow and bool(batch.complete[0]) is slow


def test_a_mission_of_300_waypoints_is_flown_to_its_end():
    # past CPython's cache of small ints (up to 256): counters compared by value
    points = [[float(i), 0.0, 1.0] for i in range(300)]
    single, batch = fly(points, points, settle_time=0.0)
    assert single.is_final and single.active_index == 299
    assert single.detection_ticks == list(range(300)) and single.complete_tick == 299
    np.testing.assert_array_equal(batch.detection_ticks, [list(range(300))])
    np.testing.assert_array_equal(batch.complete_tick, [299])


def test_batch_keep_selects_and_orders_the_rows():
    config = WaypointConfig.from_params({'waypoints': [0.0, 0.0, 1.0, 5.0, 0.0, 1.0],
                                         'settle_time': 0.0})
    batch = WaypointSequencerBatch(config, 3)
    # row 0 far away, row 1 at w1, row 2 at w1 then at w2 (complete at tick 1)
    batch.judge(0, np.array([[9.0, 9.0, 9.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]), np.zeros((3, 3)))
    batch.judge(1, np.array([[9.0, 9.0, 9.0], [2.0, 0.0, 1.0], [5.0, 0.0, 1.0]]), np.zeros((3, 3)))
    batch.keep(np.array([2, 0]))
    assert batch.n == 2
    np.testing.assert_array_equal(batch.active_index, [1, 0])
    np.testing.assert_array_equal(batch.detected_count, [2, 0])
    np.testing.assert_array_equal(batch.detection_ticks, [[0, 1], [-1, -1]])
    np.testing.assert_array_equal(batch.complete_tick, [1, -1])
    np.testing.assert_array_equal(batch.active_waypoint, [[5.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
