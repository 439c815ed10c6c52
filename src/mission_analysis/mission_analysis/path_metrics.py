"""
Path metrics of a flight: waypoint detections, completion, cross-track error, overshoot.

Pure numpy functions over a :class:`~mission_analysis.flight_record.FlightRecord`. Lengths
in m, times in integer ns of sim time (tick indices index the record's tick arrays).
The path metrics (cross-track, path deviation, overshoot, final hover error) are on the
true path, the record's states; the detections and the settle rule are the waypoint
manager's judgements, on what it read at the ticks (the measured position and velocity,
the true ones with the measurement off).
The reference trajectory r_bar is the polyline w_0 -> w_1 -> ... -> w_q (Section 2,
Figure 2), w_0 being the start position.
"""

from __future__ import annotations

from mission_analysis.flight_record import FlightRecord
import numpy as np


def active_before_judging(active_index: np.ndarray) -> np.ndarray:
    """
    Return the waypoint index that was active when each tick's state was judged (eq. 19).

    The previous tick's (after judging), and w_1 (index 0) on the first tick.
    """
    active = np.asarray(active_index, dtype=int)
    return np.concatenate([[0], active[:-1]]) if active.size else active


def detection_ticks(record: FlightRecord) -> list[int | None]:
    """
    Tick index at which each waypoint w_j was detected, None when it never was.

    Detection of w_j = the first tick whose measured position (what the waypoint manager
    judged) lies in the closed ball of radius lambda around w_j while w_j was the active
    waypoint (eq. 19). For j < q that is the tick where
    the active waypoint changes to w_{j+1}; for w_q (which stays active) it is the first tick
    inside its sphere after it became active.
    """
    mission = record.mission
    count = len(mission.waypoints)
    before = active_before_judging(record.active_index)
    out: list[int | None] = [None] * count
    switched = np.flatnonzero(record.active_index != before)
    for i in switched:
        out[int(before[i])] = int(i)
    inside = (np.linalg.norm(record.measured_position - mission.waypoints[-1], axis=1)
              <= mission.detection_radius)
    last = np.flatnonzero((before == count - 1) & inside)
    if last.size:
        out[-1] = int(last[0])
    return out


def settle_completion_tick(record: FlightRecord, last_detection: int | None) -> int | None:
    """
    Return the tick at which the waypoint manager's rule completes the mission, or None.

    From the detection of w_q on, count consecutive ticks inside its sphere with speed below
    ``settle_speed``; leaving the sphere or a fast tick resets the count; complete on the tick
    where the count exceeds ceil(settle_time / T) (the manager's rule, ticks of T, on the
    measured position and velocity it read).
    """
    if last_detection is None:
        return None
    mission = record.mission
    needed = int(np.ceil(mission.settle_time / mission.sampling_time - 1e-9))
    distance = np.linalg.norm(record.measured_position - mission.waypoints[-1], axis=1)
    speed = np.linalg.norm(record.measured_velocity, axis=1)
    settled = 0
    for i in range(last_detection, len(distance)):
        inside = distance[i] <= mission.detection_radius
        settled = settled + 1 if inside and speed[i] < mission.settle_speed else 0
        if settled > needed:
            return i
    return None


def segment_of_states(record: FlightRecord) -> np.ndarray:
    """
    0-based index j of the segment w_{j-1} -> w_j each state is flying.

    The waypoint active after the latest tick at or before the state; states before the first tick
    take the first tick's (a flight starts at tick 0, so that is segment 0; a record that starts
    later, e.g. a bag whose first ticks were lost, is on the first tick's segment, not on w_0 ->
    w_1).
    """
    latest = np.searchsorted(record.tick_t_ns, record.state_t_ns, side='right') - 1
    return np.asarray(record.active_index)[np.clip(latest, 0, None)]


def segment_ends(record: FlightRecord, j: int) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (m) of segment j (0-based): w_{j-1} -> w_j, with w_0 the start position."""
    waypoints = record.mission.waypoints
    start = record.mission.start_position if j == 0 else waypoints[j - 1]
    return start, waypoints[j]


def distance_to_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """
    Euclidean distance (m) of each point (n, 3) to the closed segment a-b.

    The perpendicular distance to the line where the projection falls inside the segment,
    the distance to the nearer end otherwise; a degenerate segment (a = b) is a point.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    length2 = float(d @ d)
    if length2 == 0.0:
        return np.linalg.norm(points - a, axis=1)
    along = np.clip((points - a) @ d / length2, 0.0, 1.0)
    return np.linalg.norm(points - (a + along[:, None] * d), axis=1)


def _rms(values: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(np.square(values)))) if values.size else None


def _max(values: np.ndarray) -> float | None:
    return float(np.max(values)) if values.size else None


def cross_track(record: FlightRecord) -> dict:
    """
    Cross-track error of every state to the segment it is flying (m).

    RMS and max over the flight and per segment (states sampled uniformly in time, so the RMS is a
    time RMS).
    """
    segment = segment_of_states(record)
    error = np.zeros(len(segment))
    per_segment = []
    for j in range(len(record.mission.waypoints)):
        mask = segment == j
        a, b = segment_ends(record, j)
        error[mask] = distance_to_segment(record.position[mask], a, b)
        per_segment.append({'segment': j + 1, 'from_m': a.tolist(), 'to_m': b.tolist(),
                            'states': int(mask.sum()), 'rms_m': _rms(error[mask]),
                            'max_m': _max(error[mask])})
    return {'rms_m': _rms(error), 'max_m': _max(error), 'segments': per_segment}


def path_deviation(record: FlightRecord) -> dict:
    """
    Distance (m) of every state to the nearest point of the whole reference polyline.

    Whichever segment that is: RMS and max. Unlike :func:`cross_track` it does not count the corner
    the detection sphere makes the vehicle cut (up to lambda from the new segment just after a
    switch) as an error.
    """
    distance = np.full(len(record.position), np.inf)
    for j in range(len(record.mission.waypoints)):
        a, b = segment_ends(record, j)
        distance = np.minimum(distance, distance_to_segment(record.position, a, b))
    return {'rms_m': _rms(distance), 'max_m': _max(distance)}


def along_track_beyond(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Signed distance (m) of each point past b along the unit vector of a -> b."""
    d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    norm = float(np.linalg.norm(d))
    if norm == 0.0:
        return np.zeros(len(points))
    return (np.asarray(points, dtype=float).reshape(-1, 3) - b) @ (d / norm)


def overshoot(record: FlightRecord, detections: list[int | None]) -> list[dict]:
    """
    Overshoot past each waypoint w_j (m), None when w_j was not detected.

    The maximum, clipped at 0, of the along-track coordinate beyond w_j measured along the
    unit vector of segment w_{j-1} -> w_j, over the states from the detection of w_j
    (inclusive) until the detection of w_{j+1} (exclusive; for w_q, or when w_{j+1} was not
    detected, until the end of the record).
    """
    out = []
    t = record.state_t_ns
    for j, tick in enumerate(detections):
        entry: dict = {'waypoint': j + 1, 'overshoot_m': None, 'window_s': None}
        if tick is not None:
            start = record.tick_t_ns[tick]
            after = detections[j + 1] if j + 1 < len(detections) else None
            end = record.tick_t_ns[after] if after is not None else t[-1] + 1
            mask = (t >= start) & (t < end)
            a, b = segment_ends(record, j)
            beyond = along_track_beyond(record.position[mask], a, b)
            entry['overshoot_m'] = max(0.0, float(beyond.max())) if beyond.size else 0.0
            entry['window_s'] = [start / 1e9, float(t[mask][-1]) / 1e9 if mask.any() else None]
        out.append(entry)
    return out


def final_hover_error(record: FlightRecord) -> float:
    """Distance (m) of the last state to the last waypoint w_q."""
    return float(np.linalg.norm(record.position[-1] - record.mission.waypoints[-1]))
