"""compute_metrics and timing on a synthetic flight with known answers, and jsonable."""

from __future__ import annotations

from mission_analysis.metrics import compute_metrics, jsonable
import numpy as np
import pytest
from synthetic_flights import make_mission, tick_held_record

START_NS = 10_000_000_000   # the first state at 10 s: tick k = 100 + tick index


def out_and_back(**overrides):
    """
    From [0, 0, 0] to w1 = [0, 0, 1], w2 = [0.6, 0, 1] and back to w3 = w1.

    One position per tick held for its 10 states (lambda 0.5 m, settle below 0.1 m/s for more than
    ceil(1.0 / 0.1) = 10 ticks):.

    tick 0 at the start; 1 at w1 (detects w1); 2..13 hovering at w1 = w3 (0.6 m from w2, inside
    w3's sphere while w3 is not active); 14 at [0.3, 0, 1], 0.3 m from both w2 (detects w2) and
    w3; 15..25 at w3 (15 detects w3, settled 1..11 ticks: complete on 25); 26, the last state,
    at [0, 0.3, 0.6], 0.5 m from w3. All at 0.05 m/s but tick 0 and 14 (1 m/s).
    """
    mission = make_mission([[0.0, 0.0, 1.0], [0.6, 0.0, 1.0], [0.0, 0.0, 1.0]])
    positions = ([[0.0, 0.0, 0.0]] + [[0.0, 0.0, 1.0]] * 13 + [[0.3, 0.0, 1.0]]
                 + [[0.0, 0.0, 1.0]] * 11 + [[0.0, 0.3, 0.6]])
    speeds = [1.0] + [0.05] * 13 + [1.0] + [0.05] * 12
    return tick_held_record(mission, positions, speeds, start_ns=START_NS, **overrides)


def test_timing_and_summary_of_a_known_flight():
    metrics = compute_metrics(out_and_back())
    assert metrics['waypoints'] == [
        {'index': 1, 'position_m': [0.0, 0.0, 1.0], 'detected_tick': 101,
         'detected_time_s': 10.1},
        {'index': 2, 'position_m': [0.6, 0.0, 1.0], 'detected_tick': 114,
         'detected_time_s': 11.4},
        {'index': 3, 'position_m': [0.0, 0.0, 1.0], 'detected_tick': 115,
         'detected_time_s': 11.5}]
    # the settle count starts at w3's detection (tick 15), not while w3's sphere was visited
    # with w2 or w1 active: complete on tick 25, 12.5 s
    assert metrics['completed'] is True and metrics['mission_time_s'] == 12.5
    assert metrics['settle_rule_time_s'] == 12.5
    assert metrics['completion_source'] == 'settle rule'
    # 27 ticks, 26 x 10 + 1 states from 10 s to 12.6 s
    assert (metrics['states'], metrics['ticks'], metrics['duration_s']) == (261, 27, 2.6)
    assert metrics['final_position_m'] == [0.0, 0.3, 0.6]
    assert metrics['final_hover_error_m'] == 0.5    # 0.3^2 + 0.4^2 = 0.25
    # never past a waypoint along its segment: 0 for each, their maximum 0
    assert [o['overshoot_m'] for o in metrics['overshoot']] == [0.0, 0.0, 0.0]
    assert metrics['max_overshoot_m'] == 0.0
    assert metrics['problems'] == []


@pytest.mark.parametrize('complete_ns, mission_s, problem', [
    (12_500_000_000, 12.5, False),    # the status agrees with the settle rule
    (12_000_000_000, 12.0, True),     # it says complete before the settle rule would
    (None, None, True),               # it never says complete
])
def test_mission_status_against_the_settle_rule(complete_ns, mission_s, problem):
    metrics = compute_metrics(out_and_back(status_known=True, status_complete_ns=complete_ns))
    assert metrics['mission_time_s'] == mission_s and metrics['settle_rule_time_s'] == 12.5
    assert metrics['completed'] is (mission_s is not None)
    assert metrics['completion_source'] == 'mission status'
    assert any('settle rule' in p for p in metrics['problems']) is problem


def test_jsonable_turns_numpy_values_into_python_ones():
    value = {1: np.float64(np.nan), 'a': (np.int64(3), np.bool_(True), True, 2.5, np.inf,
                                          'text', None),
             'b': np.array([[1, 2]]), 'c': np.float32(0.5)}
    result = jsonable(value)
    assert result == {'1': None, 'a': [3, True, True, 2.5, None, 'text', None], 'b': [[1, 2]],
                      'c': 0.5}
    assert [type(v) for v in result['a'][:4]] == [int, bool, bool, float]
    assert type(result['b'][0][0]) is int and type(result['c']) is float
