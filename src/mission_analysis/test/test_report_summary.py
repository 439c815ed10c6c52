"""The summary report.md leads with, on hand-made metrics (numbers chosen, not computed)."""

from __future__ import annotations

from mission_analysis.report import report_markdown, summary


def metrics(completed: bool) -> dict:
    """Three segments; the largest max is on segment 2, the largest RMS on segment 3."""
    band = {'fraction_inside': 0.9, 'max_ratio': 1.25, 'ticks': 10}
    return {
        'source': 'hand-made', 'states': 10, 'ticks': 1, 'duration_s': 40.0,
        'completed': completed, 'mission_time_s': 33.3 if completed else None,
        'completion_source': 'mission status',
        'waypoints': [{'index': j, 'position_m': [0.0, 0.0, j], 'detected_time_s': t}
                      for j, t in ((1, 6.1), (2, 12.1), (3, 18.1 if completed else None))],
        'cross_track': {'rms_m': 0.12, 'max_m': 0.5, 'segments': [
            {'segment': 1, 'states': 5, 'rms_m': 0.01, 'max_m': 0.02},
            {'segment': 2, 'states': 5, 'rms_m': 0.10, 'max_m': 0.50},
            {'segment': 3, 'states': 5, 'rms_m': 0.20, 'max_m': 0.30}]},
        'overshoot': [{'overshoot_m': 0.0}, {'overshoot_m': 0.004}, {'overshoot_m': 0.0015}],
        'sliding_band': {'x': band, 'y': band, 'z': {**band, 'fraction_inside': 0.5}},
        'sliding_band_true': {'x': band, 'y': {**band, 'max_ratio': 2.5}, 'z': band},
    }


def test_summary_names_completion_worst_cross_track_band_and_worst_segment():
    assert summary(metrics(completed=True)) == [
        '- **Completed** at 33.30 s of sim time (mission status); 3 of 3 waypoints detected.',
        '- Worst cross-track error 0.500 m, on segment 2 (w1 -> w2); RMS over the flight '
        '0.120 m.',
        "- Band \\|s^i\\| <= delta_d^i once s_bar^i = 0, the guidance's s_k (from what it read), "
        'x / y / z: 90.0 % / 90.0 % / 50.0 % of the ticks; largest \\|s^i\\| / delta_d^i 1.25 / '
        '1.25 / 1.25.',
        '- Band \\|s^i\\| <= delta_d^i once s_bar^i = 0, s_k of the true state, x / y / z: '
        '90.0 % / 90.0 % / 90.0 % of the ticks; largest \\|s^i\\| / delta_d^i 1.25 / 2.50 / 1.25.',
        '- Worst segment (largest cross-track RMS): segment 3 (w2 -> w3), RMS 0.200 m, max '
        '0.300 m, overshoot past w3 0.0015 m.']


def test_unfinished_flight_says_so_with_the_waypoints_detected():
    assert summary(metrics(completed=False))[0] == (
        '- **Not completed** within the 40.00 s recorded; 2 of 3 waypoints detected.')


def test_the_report_leads_with_the_summary_before_the_long_tables():
    m = metrics(completed=True)
    m.update(mission={'detection_radius_m': 0.5, 'sampling_time_s': 0.1,
                      'convergence_steps': [60, 60, 60], 'delta_d_m': [0.021, 0.021, 0.01575],
                      'd_0_m': [0.0, 0.0, 0.0], 'start_position_m': [0.0, 0.0, 0.0]},
             condition_22=[], problems=[], path_deviation={'rms_m': 0.1, 'max_m': 0.2},
             max_overshoot_m=0.004, tilt_deg={'vehicle_max': 5.0, 'setpoint_max': 5.0},
             thrust_n={'min': 9.0, 'max': 11.0}, final_hover_error_m=0.002,
             limits={'configured': {'control_input_limit_m_s2': [None] * 3,
                                    'max_tilt_deg': None, 'thrust_min_n': None,
                                    'thrust_max_n': None},
                     'any': {'ticks': 0, 'fraction': 0.0, 'seconds': 0.0}},
             chattering={'u': {a: {'total_m_s2': 1.0, 'per_second_m_s3': 0.1}
                               for a in 'xyz'}})
    text = report_markdown(m, [])
    order = [text.index(heading) for heading in (
        '## Summary', '**Completed**', '## Metrics', '## Per waypoint',
        '## Condition (22) per segment')]
    assert order == sorted(order)
