"""
Synthetic missions and flights with known answers, for the metric tests (imported by them).

States every 10 ms, guidance ticks every T = 0.1 s (every tenth state), as on the paper
config. The active waypoint follows the waypoint manager's rule (eq. 19) on the tick states.
"""

from __future__ import annotations

from pathlib import Path

from mission_analysis.flight_record import FlightRecord, Mission
import numpy as np

PAPER_MISSION = Path(__file__).resolve().parents[3] / 'config' / 'paper_mission.yaml'
STATE_NS = 10_000_000
TICK_NS = 100_000_000


def make_mission(waypoints, start=(0.0, 0.0, 0.0), **overrides) -> Mission:
    """Return a mission with the paper's Table 2 values unless overridden."""
    values = {
        'waypoints': np.array(waypoints, dtype=float),
        'start_position': np.array(start, dtype=float), 'detection_radius': 0.5,
        'sampling_time': 0.1, 'sampling_period_ns': TICK_NS,
        'convergence_steps': np.array([60, 60, 60]), 'delta_d': np.array([0.021, 0.021, 0.01575]),
        'd_0': np.zeros(3), 'disturbance_force_min': np.array([-0.2, -0.2, -0.15]),
        'disturbance_force_max': np.array([0.2, 0.2, 0.15]),
        'wind_force_min': np.array([-0.2, -0.2, -0.15]),
        'wind_force_max': np.array([0.2, 0.2, 0.15]), 'wind_period_ns': TICK_NS, 'mass': 1.0,
        'gravity': 9.81, 'control_input_limit': np.zeros(3), 'max_tilt': 0.0, 'thrust_min': 0.0,
        'thrust_max': 0.0, 'settle_speed': 0.1, 'settle_time': 1.0}
    values.update(overrides)
    return Mission(**values)


def sequence_active(tick_positions: np.ndarray, mission: Mission) -> np.ndarray:
    """
    Return the waypoint manager's active index after judging each tick (eq. 19).

    One switch per tick; the last waypoint stays active.
    """
    j, out = 0, []
    last = len(mission.waypoints) - 1
    for p in tick_positions:
        if j < last and np.linalg.norm(p - mission.waypoints[j]) <= mission.detection_radius:
            j += 1
        out.append(j)
    return np.array(out, dtype=int)


def make_record(mission: Mission, positions: np.ndarray, velocity: np.ndarray | None = None,
                start_ns: int = 0, **overrides) -> FlightRecord:
    """
    Return a record of the given state positions (n, 3), n a multiple of 10 plus 1.

    The first state at ``start_ns`` (a multiple of T); everything else at rest values (identity
    attitude, hover thrust, u = 0, s = 0) unless overridden.
    """
    positions = np.asarray(positions, dtype=float)
    n = len(positions)
    t = start_ns + np.arange(n, dtype=np.int64) * STATE_NS
    if velocity is None:
        velocity = np.gradient(positions, 0.01, axis=0) if n > 1 else np.zeros((n, 3))
    velocity = np.asarray(velocity, dtype=float)
    tick_t = t[t % TICK_NS == 0]
    m = len(tick_t)
    active = sequence_active(positions[::10], mission)
    identity = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    at_ticks = t % TICK_NS == 0
    values = {
        'mission': mission, 'state_t_ns': t, 'position': positions,
        'velocity': np.asarray(velocity), 'quaternion': identity, 'tick_t_ns': tick_t,
        'tick_k': tick_t // TICK_NS, 'active_index': active,
        'active_waypoint': mission.waypoints[active], 'sliding_surface': np.zeros((m, 3)),
        'reaching_reference': np.zeros((m, 3)), 'control_input': np.zeros((m, 3)),
        'applied_control_input': np.zeros((m, 3)), 'thrust': np.full(m, mission.mass * 9.81),
        'attitude_setpoint': np.tile([0.0, 0.0, 0.0, 1.0], (m, 1)),
        'measured_position': positions[at_ticks], 'measured_velocity': velocity[at_ticks],
        'true_position': positions[at_ticks], 'true_velocity': velocity[at_ticks],
        'wind_t_ns': tick_t,
        'wind_force': np.zeros((m, 3)), 'status_known': False, 'status_complete_ns': None,
        'source': 'synthetic'}
    values.update(overrides)
    return FlightRecord(**values)


def polyline_path(points, seconds_per_leg: float) -> np.ndarray:
    """
    Positions at 100 Hz moving at constant speed along ``points``, one leg per ``seconds_per_leg``.

    Ending on the last point.
    """
    points = np.asarray(points, dtype=float)
    steps = int(round(seconds_per_leg * 100))
    legs = [points[i] + np.linspace(0.0, 1.0, steps, endpoint=False)[:, None]
            * (points[i + 1] - points[i]) for i in range(len(points) - 1)]
    return np.vstack(legs + [points[-1:]])


def tick_held_record(mission: Mission, tick_positions, tick_speeds, **overrides) -> FlightRecord:
    """
    States every 10 ms, each tick's position and speed (along x) held until the next tick.

    The last tick's state the last state.
    """
    positions = np.repeat(np.asarray(tick_positions, dtype=float), 10, axis=0)[:-9]
    speeds = np.repeat(np.asarray(tick_speeds, dtype=float), 10)[:-9]
    velocity = np.column_stack([speeds, np.zeros(len(speeds)), np.zeros(len(speeds))])
    return make_record(mission, positions, velocity, **overrides)
