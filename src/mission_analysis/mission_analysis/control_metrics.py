"""
Sliding-mode and command metrics of a flight: the +-delta_d band (Section 4.2, Fig. 7), condition.

(22), tilt and thrust, time at the configured limits, chattering of u (Fig. 8).

The band is counted twice: for s_k as the guidance computed it from what it read (the
record's ``sliding_surface``, from the measured position and velocity) and for s_k of the
true state (:func:`true_sliding_surface`); with the measurement off the two are the same
numbers. Pure numpy functions. Units: s and delta_d in m, u in m/s^2, thrust in N, angles
in rad inside and degrees in the reported numbers, times in s.
"""

from __future__ import annotations

from mission_analysis.flight_record import FlightRecord
from mission_analysis.phases import phase_of_ticks, phase_starts
import numpy as np
from smc_guidance.sliding_mode import reference_state, sliding_variable

AXES = ('x', 'y', 'z')
U_TOLERANCE = 1e-9       # m/s^2: u and the applied u differ by more => a limit acted
ANGLE_TOLERANCE = 1e-9   # rad
THRUST_TOLERANCE = 1e-9  # relative


def band_counts(s: np.ndarray, s_bar: np.ndarray, delta_d: np.ndarray) -> dict:
    """
    Count, per axis, the ticks on the sliding surface that lie in the +-delta_d band.

    Over the ticks where s_bar^i = 0 (eq. 21: the phase's k >= k_{j-1} + tau^i, or
    s_0^i = 0): how many, how many with |s^i| <= delta_d^i, that fraction, and the largest
    |s^i| / delta_d^i (None when there is no such tick or delta_d^i = 0).
    """
    s = np.asarray(s, dtype=float).reshape(-1, 3)
    s_bar = np.asarray(s_bar, dtype=float).reshape(-1, 3)
    out = {}
    for i, axis in enumerate(AXES):
        mask = s_bar[:, i] == 0.0
        values = np.abs(s[mask, i])
        inside = int(np.count_nonzero(values <= delta_d[i]))
        ratio = (float(values.max() / delta_d[i])
                 if values.size and delta_d[i] > 0.0 else None)
        out[axis] = {'ticks': int(mask.sum()), 'inside': inside,
                     'outside': int(mask.sum()) - inside,
                     'fraction_inside': inside / int(mask.sum()) if mask.any() else None,
                     'max_ratio': ratio}
    return out


def true_sliding_surface(record: FlightRecord) -> np.ndarray:
    """
    Return s_k of the true state at every tick (m, (m, 3)).

    s_k = sigma^T (x_k - x_bar_k) (eq. 12) with x_k = [r_G, r_G dot] the true position and
    velocity at the tick and x_bar_k = [w_j, 0] the tick's active waypoint (after its
    judgement, the one the guidance used); the same operations as the guidance's, so it is
    the recorded s_k bit for bit when the guidance read the true state.
    """
    state = np.concatenate([record.true_position, record.true_velocity], axis=-1)
    return sliding_variable(state, reference_state(record.active_waypoint))


def sliding_band(record: FlightRecord, s: np.ndarray | None = None) -> dict:
    """
    :func:`band_counts` over the whole flight and per reaching phase (segment j).

    Of ``s`` (m, (m, 3)), default the guidance's s_k (the record's ``sliding_surface``); the
    ticks counted are the ones where the guidance's s_bar^i = 0 whichever s is counted.
    """
    s = record.sliding_surface if s is None else np.asarray(s, dtype=float)
    delta = record.mission.delta_d
    phase = phase_of_ticks(record.active_index)
    per_phase = []
    for p, start in enumerate(phase_starts(record.active_index)):
        mask = phase == p
        per_phase.append({'segment': int(record.active_index[start]) + 1,
                          **band_counts(s[mask], record.reaching_reference[mask], delta)})
    return {**band_counts(s, record.reaching_reference, delta), 'phases': per_phase}


def condition_22(s_0: np.ndarray, convergence_steps: np.ndarray,
                 delta_d: np.ndarray) -> list[str]:
    """
    Condition (22), tau^i < |s_0^i| / (2 delta_d^i), per axis: 'satisfied', 'violated'.

    Or 'not applicable' when s_0^i = 0 (nothing to reach); delta_d^i = 0 counts as satisfied.
    """
    verdicts = []
    for s0, tau, delta in zip(np.abs(np.asarray(s_0, dtype=float)), convergence_steps, delta_d):
        if s0 == 0.0:
            verdicts.append('not applicable')
        elif delta == 0.0 or tau < s0 / (2.0 * delta):
            verdicts.append('satisfied')
        else:
            verdicts.append('violated')
    return verdicts


def condition_22_per_segment(record: FlightRecord) -> list[dict]:
    """Condition (22) for every reaching phase, from its s_0 (s at the phase's first tick)."""
    mission = record.mission
    out = []
    for start in phase_starts(record.active_index):
        s_0 = record.sliding_surface[start]
        bound = [float(abs(s) / (2.0 * d)) if d > 0.0 else None
                 for s, d in zip(s_0, mission.delta_d)]
        out.append({'segment': int(record.active_index[start]) + 1,
                    'waypoint_m': record.active_waypoint[start].tolist(),
                    'k_start': int(record.tick_k[start]), 's_0_m': s_0.tolist(),
                    'tau': mission.convergence_steps.tolist(),
                    'bound_samples': bound,
                    'verdict': condition_22(s_0, mission.convergence_steps, mission.delta_d)})
    return out


def tilt_rad(quaternion: np.ndarray) -> np.ndarray:
    """
    Angle (rad) between the body z axis and the world z axis for [x, y, z, w] quaternions.

    2 atan2(sqrt(x^2 + y^2), sqrt(z^2 + w^2)), so cos(tilt) = R(q)_33.
    """
    q = np.asarray(quaternion, dtype=float).reshape(-1, 4)
    return 2.0 * np.arctan2(np.hypot(q[:, 0], q[:, 1]), np.hypot(q[:, 2], q[:, 3]))


def limit_usage(u: np.ndarray, u_applied: np.ndarray, record: FlightRecord) -> dict:
    """
    Ticks at which a configured limit changed the command, from u (eq. 23) vs applied u.

    any: max_i |u_i - u_applied_i| > 1e-9 m/s^2. Attributed to: the u bound of axis i when
    |u_i| > limit_i (u_bound: on any axis); the tilt bound when the command changed and the
    applied F_bar = m (u_applied - g_G) sits at max_tilt (within 1e-9 rad); the thrust range
    when the command changed and |F_bar| sits at thrust_min or thrust_max (within 1e-9
    relative). Seconds = ticks x T (each command is held for T).
    """
    mission = record.mission
    u = np.asarray(u, dtype=float).reshape(-1, 3)
    u_applied = np.asarray(u_applied, dtype=float).reshape(-1, 3)
    n = len(u)
    changed = (np.max(np.abs(u - u_applied), axis=1) > U_TOLERANCE if n
               else np.zeros(0, dtype=bool))
    force = mission.mass * (u_applied + np.array([0.0, 0.0, mission.gravity]))
    magnitude = np.linalg.norm(force, axis=1)
    flags: dict[str, np.ndarray] = {}
    for i, axis in enumerate(AXES):
        bound = mission.control_input_limit[i]
        if bound > 0.0:
            flags[f'u_bound_{axis}'] = np.abs(u[:, i]) > bound
    if flags:
        flags['u_bound'] = np.any(np.column_stack(list(flags.values())), axis=1)
    if mission.max_tilt > 0.0:
        tilt = np.arctan2(np.hypot(force[:, 0], force[:, 1]), force[:, 2])
        flags['tilt'] = changed & (np.abs(tilt - mission.max_tilt) <= ANGLE_TOLERANCE)
    if mission.thrust_min > 0.0 or mission.thrust_max > 0.0:
        at = np.zeros(n, dtype=bool)
        for bound in (mission.thrust_min, mission.thrust_max):
            if bound > 0.0:
                at |= np.abs(magnitude - bound) <= THRUST_TOLERANCE * bound
        flags['thrust'] = changed & at
    flags['any'] = changed

    def entry(mask: np.ndarray) -> dict:
        count = int(np.count_nonzero(mask))
        return {'ticks': count, 'fraction': count / n if n else None,
                'seconds': count * mission.sampling_time}

    return {'configured': _configured_limits(record), **{k: entry(v) for k, v in flags.items()}}


def _configured_limits(record: FlightRecord) -> dict:
    m = record.mission
    return {'control_input_limit_m_s2': [float(v) if v > 0.0 else None
                                         for v in m.control_input_limit],
            'max_tilt_deg': float(np.degrees(m.max_tilt)) if m.max_tilt > 0.0 else None,
            'thrust_min_n': m.thrust_min if m.thrust_min > 0.0 else None,
            'thrust_max_n': m.thrust_max if m.thrust_max > 0.0 else None}


def total_variation(u: np.ndarray, phase: np.ndarray | None = None) -> np.ndarray:
    """
    sum_k |u_{k+1} - u_k| per axis (m/s^2); with ``phase``.

    Only over consecutive ticks of the same reaching phase (the jumps at waypoint switches left
    out).
    """
    u = np.asarray(u, dtype=float).reshape(-1, 3)
    steps = np.abs(np.diff(u, axis=0))
    if phase is not None:
        phase = np.asarray(phase)
        steps = steps[phase[1:] == phase[:-1]]
    return steps.sum(axis=0)


def chattering(record: FlightRecord) -> dict:
    """
    Total variation of u (eq. 23) and of the applied u per axis, in all and per second of ticks.

    With and without the steps across waypoint switches.
    """
    t = record.tick_t_ns
    span = (t[-1] - t[0]) / 1e9 if len(t) > 1 else 0.0
    phase = phase_of_ticks(record.active_index)
    out = {}
    for name, u in (('u', record.control_input), ('u_applied', record.applied_control_input)):
        total = total_variation(u)
        within = total_variation(u, phase)
        out[name] = {axis: {'total_m_s2': float(total[i]),
                            'per_second_m_s3': float(total[i] / span) if span else None,
                            'within_phases_m_s2': float(within[i]),
                            'within_phases_per_second_m_s3': (float(within[i] / span)
                                                              if span else None)}
                     for i, axis in enumerate(AXES)}
    return out
