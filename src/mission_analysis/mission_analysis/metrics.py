"""
All metrics of one flight as a JSON-able dict (:func:`compute_metrics`).

Pure functions over a :class:`~mission_analysis.flight_record.FlightRecord`; the path metrics
are in :mod:`mission_analysis.path_metrics`, the sliding-mode and command metrics in
:mod:`mission_analysis.control_metrics` (definitions in their docstrings). Units are in the
key names: ``_m``, ``_s``, ``_deg``, ``_n`` (N), ``_m_s2`` (m/s^2).

Truth and measurement (the simulator's measurement options): ``sliding_band`` is the band of
s_k as the guidance computed it, from the position and velocity it read (the key's meaning
since before the measurement model), ``sliding_band_true`` the band of s_k of the true state
over the same ticks; the two are equal with the measurement off. The path metrics
(``cross_track``, ``path_deviation``, ``overshoot``, ``final_hover_error_m``,
``final_position_m``) are on the true path; the detections and the settle rule are the
waypoint manager's, judged on what it read.
"""

from __future__ import annotations

import math
from typing import Any

from mission_analysis import control_metrics as cm
from mission_analysis import path_metrics as pm
from mission_analysis.flight_record import FlightRecord
import numpy as np


def mission_summary(record: FlightRecord) -> dict:
    """Return the configuration the metrics refer to (Table 2 names)."""
    m = record.mission
    return {'waypoints_m': m.waypoints.tolist(), 'start_position_m': m.start_position.tolist(),
            'detection_radius_m': m.detection_radius, 'sampling_time_s': m.sampling_time,
            'convergence_steps': m.convergence_steps.tolist(), 'delta_d_m': m.delta_d.tolist(),
            'd_0_m': m.d_0.tolist(), 'settle_speed_m_s': m.settle_speed,
            'settle_time_s': m.settle_time}


def timing(record: FlightRecord, detections: list[int | None]) -> dict:
    """
    Return the detection time of each waypoint and the mission time (completion, s).

    Completion is the flight's own mission status when the record carries it (the bag's
    /mission/status, the offline runner's summary.json), else the waypoint manager's settle
    rule applied to the states (:func:`path_metrics.settle_completion_tick`).
    """
    waypoints = []
    for j, tick in enumerate(detections):
        waypoints.append({'index': j + 1,
                          'position_m': record.mission.waypoints[j].tolist(),
                          'detected_tick': None if tick is None else int(record.tick_k[tick]),
                          'detected_time_s': (None if tick is None
                                              else record.tick_t_ns[tick] / 1e9)})
    settle = pm.settle_completion_tick(record, detections[-1])
    settle_s = None if settle is None else record.tick_t_ns[settle] / 1e9
    if record.status_known:
        ns = record.status_complete_ns
        mission_s, source = (None if ns is None else ns / 1e9), 'mission status'
    else:
        mission_s, source = settle_s, 'settle rule'
    return {'waypoints': waypoints, 'completed': mission_s is not None,
            'mission_time_s': mission_s, 'completion_source': source,
            'settle_rule_time_s': settle_s}


def compute_metrics(record: FlightRecord) -> dict:
    """Every metric of the flight (keys and definitions: the module docstrings)."""
    detections = pm.detection_ticks(record)
    times = timing(record, detections)
    problems = list(record.problems)
    if record.status_known and times['settle_rule_time_s'] != times['mission_time_s']:
        problems.append(f"the mission status says complete at {times['mission_time_s']} s, the "
                        f"settle rule on the recorded states at {times['settle_rule_time_s']} s")
    vehicle_tilt = cm.tilt_rad(record.quaternion)
    setpoint_tilt = cm.tilt_rad(record.attitude_setpoint)
    metrics = {
        'source': record.source,
        'mission': mission_summary(record),
        'duration_s': (record.state_t_ns[-1] - record.state_t_ns[0]) / 1e9,
        'states': int(len(record.state_t_ns)), 'ticks': int(len(record.tick_t_ns)),
        **times,
        'cross_track': pm.cross_track(record),
        'path_deviation': pm.path_deviation(record),
        'overshoot': pm.overshoot(record, detections),
        'sliding_band': cm.sliding_band(record),
        'sliding_band_true': cm.sliding_band(record, cm.true_sliding_surface(record)),
        'condition_22': cm.condition_22_per_segment(record),
        'tilt_deg': {'vehicle_max': float(np.degrees(vehicle_tilt.max())),
                     'setpoint_max': float(np.degrees(setpoint_tilt.max()))},
        'thrust_n': {'min': float(record.thrust.min()), 'max': float(record.thrust.max())},
        'limits': cm.limit_usage(record.control_input, record.applied_control_input, record),
        'final_hover_error_m': pm.final_hover_error(record),
        'final_position_m': record.position[-1].tolist(),
        'chattering': cm.chattering(record),
        'problems': problems,
    }
    overshoots = [o['overshoot_m'] for o in metrics['overshoot'] if o['overshoot_m'] is not None]
    metrics['max_overshoot_m'] = max(overshoots) if overshoots else None
    return jsonable(metrics)


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python numbers and lists, NaN/inf as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value
