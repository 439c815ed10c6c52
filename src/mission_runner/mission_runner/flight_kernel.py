"""
The attitude steps between two guidance ticks, compiled: PD, allocation, plant, metrics.

One call of :func:`fly_steps` flies every row (mission) of a batch through its attitude
steps with the tick's setpoints and the wind held: at each step the measured state is
accounted in the per-step metrics (:class:`mission_runner.batch_loop.MissionMetrics`), the
attitude PD gives the torque (:func:`smc_guidance.compiled_pd.pd_torque`), the rotor
allocation the rotor speed commands and the plant integrates to the next step
(:func:`quad_sim.fast_plant.rotor_command` and :func:`quad_sim.fast_plant.physics_steps`,
the simulator node's plant). The pieces stay in their packages (the plant in quad_sim, the
PD in smc_guidance, neither importing the other); this module, above both, composes them.
The batch loop calls it with N rows, the offline runner's :class:`ClosedLoop` with one, so
both fly the same machine code and row i equals the single run of its seed bit for bit; with
the plant's odometry noise on, both hand it the same per-step noise
(:class:`quad_sim.measurement.OdometryNoise`).

numba compiles it with ``cache=True``: the first run on a machine compiles (some seconds),
every later process loads the machine code from numba's cache. numba does not see a change
in a compiled function of another file (numba's "Notes on Caching"), so
:func:`_refresh_stale_cache` drops this module's cache when the sources it composes change.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

from mission_runner.mission_config import MissionConfig
from numba import njit
import numpy as np
import quad_sim.fast_plant
from quad_sim.fast_plant import physics_steps, plant_constants, rotor_command
import quad_sim.measurement
from quad_sim.measurement import perturbed_attitude
import smc_guidance.compiled_pd
from smc_guidance.compiled_pd import pd_torque


_SLACK_M = 1e-6
"""Absolute margin (m) of the skip tests of :func:`_account_step`: far above the rounding error
of a distance computed in float64 (about 1e-16 of the coordinates' size, 1e-13 m at 1 km)."""
_SLACK = 1e-9
"""Relative margin of the same tests, far above a few float64 ulps (1e-16 each)."""
_TILT_FILTERED = 3.0
"""Largest running tilt maximum (rad, about 172 deg) below which steps are filtered by the
tilt threshold (:func:`_tilt_threshold`); above it, every step's tilt is computed."""


@njit(cache=True)
def _segment_distance2(px, py, pz, start, segment, length2):
    """
    Return the square of :func:`mission_runner.batch_loop.segment_distance` (m^2).

    Of one position (m), before its square root.
    """
    rx, ry, rz = px - start[0], py - start[1], pz - start[2]
    along = ((rx * segment[0] + ry * segment[1]) + rz * segment[2]) / length2
    along = min(max(along, 0.0), 1.0)
    dx, dy, dz = rx - along * segment[0], ry - along * segment[1], rz - along * segment[2]
    return (dx * dx + dy * dy) + dz * dz


@njit(cache=True)
def _tilt_threshold(max_tilt):
    """
    Return the ratio (q_x^2 + q_y^2) / (q_z^2 + q_w^2) under which no tilt exceeds ``max_tilt``.

    The tilt 2 atan2(sqrt(q_x^2 + q_y^2), sqrt(q_z^2 + q_w^2)) grows strictly with that ratio,
    which is tan^2(tilt / 2); the threshold is 1e-6 (relative) below the maximum's ratio, so a
    step under it is at least 5e-8 rad less tilted than ``max_tilt`` for any maximum up to
    :data:`_TILT_FILTERED` (``1e-6 sqrt(r) / (1 + r)`` rad at ratio r, r <= tan^2(1.5)), some
    1e7 times the rounding error of the computed tilt: its computed tilt cannot change the
    maximum, and need not be computed. -1 (nothing filtered) above :data:`_TILT_FILTERED` or
    for a NaN maximum.
    """
    if max_tilt < _TILT_FILTERED:
        half = math.tan(0.5 * max_tilt)
        return half * half * (1.0 - 1e-6)
    return -1.0


@njit(cache=True)
def _open_row(i, sums, detected):
    """
    Return row ``i``'s running per-step metrics as a tuple of scalars (``_account_step``'s).

    Its maxima, sums of squares, tilt threshold, step count, the overshoot of its latest
    detected waypoint (0 if none) and its last position.
    """
    cross_max, cross_sum2, path_max, path_sum2, max_tilt, steps, overshoot, final = sums
    last = detected[i] - 1
    excess = overshoot[i, last] if last >= 0 else 0.0
    return (cross_max[i], cross_sum2[i], path_max[i], path_sum2[i], max_tilt[i],
            _tilt_threshold(max_tilt[i]), steps[i], excess, final[i, 0], final[i, 1],
            final[i, 2])


@njit(cache=True)
def _close_row(i, tally, sums, detected):
    """Store row ``i``'s running metrics ``tally`` (:func:`_open_row`) back in ``sums``."""
    cross_max, cross_sum2, path_max, path_sum2, max_tilt, steps, overshoot, final = sums
    cross_max[i], cross_sum2[i], path_max[i], path_sum2[i], max_tilt[i] = tally[:5]
    steps[i] = tally[6]
    last = detected[i] - 1
    if last >= 0:
        overshoot[i, last] = tally[7]
    final[i, 0], final[i, 1], final[i, 2] = tally[8:]


@njit(cache=True)
def _account_step(state, first, j, last, geometry, reach, origin, tally):
    """
    Return ``tally`` (:func:`_open_row`) with one more step of ``state`` (17) accounted.

    Per-step metrics (``batch_loop`` docstring): cross-track and distance to the polyline (max
    and sum of squares), overshoot, tilt, last position; ``j`` the active segment, ``last``
    the latest detected waypoint (-1: none), both fixed between two ticks.

    The nearest segment is found on the squared distances: the square root is monotonic
    and correctly rounded, so the root of the least square is the least root. At the row's
    ``first`` step of a call every segment's distance is computed and kept (``reach``, with
    the position in ``origin``); at a later step a segment other than the active one is
    skipped when the triangle inequality proves it farther than the active one, its distance
    now being at least its distance then less the distance moved since, with margins
    (:data:`_SLACK`, :data:`_SLACK_M`) that cover the rounding of every term: a skipped
    segment could not have been the least. The tilt is computed only when it could raise the
    maximum (:func:`_tilt_threshold`). So every metric is the value of computing it all.
    """
    starts, segments, length2, directions, waypoints = geometry
    (cross_max, cross_sum2, path_max, path_sum2, max_tilt, threshold, steps, overshoot,
     _, _, _) = tally
    px, py, pz = state[0], state[1], state[2]
    distance2 = _segment_distance2(px, py, pz, starts[j], segments[j], length2[j])
    distance = math.sqrt(distance2)
    nearest2 = distance2
    if first:
        origin[0], origin[1], origin[2] = px, py, pz
        bound = 0.0
    else:
        dx, dy, dz = px - origin[0], py - origin[1], pz - origin[2]
        moved = math.sqrt((dx * dx + dy * dy) + dz * dz)
        bound = (distance + moved) * (1.0 + _SLACK) + _SLACK_M
    for m in range(starts.shape[0]):
        if m != j and (first or not reach[m] * (1.0 - _SLACK) > bound):
            other2 = _segment_distance2(px, py, pz, starts[m], segments[m], length2[m])
            if first:
                reach[m] = math.sqrt(other2)
            nearest2 = min(nearest2, other2)
    cross_max = max(cross_max, distance)
    cross_sum2 += distance * distance
    nearest = math.sqrt(nearest2)
    path_max = max(path_max, nearest)
    path_sum2 += nearest * nearest
    if last >= 0:
        w, e = waypoints[last], directions[last]
        excess = ((px - w[0]) * e[0] + (py - w[1]) * e[1]) + (pz - w[2]) * e[2]
        overshoot = max(overshoot, excess)
    qx, qy, qz, qw = state[6], state[7], state[8], state[9]
    if not (qx * qx + qy * qy) < threshold * (qz * qz + qw * qw):
        tilt = 2.0 * math.atan2(math.hypot(qx, qy), math.hypot(qz, qw))
        raised = max(max_tilt, tilt)
        if raised != max_tilt:
            max_tilt, threshold = raised, _tilt_threshold(raised)
    return (cross_max, cross_sum2, path_max, path_sum2, max_tilt, threshold, steps + 1,
            overshoot, px, py, pz)


@njit(cache=True)
def fly_steps(states, steps, thrust, setpoints, winds, pd_on, plant, pd, with_metrics,
              geometry, active, detected, sums, record, torques, odometry_noise):
    """
    Fly row i of ``states`` (N, 17) ``steps[i]`` attitude steps, in place.

    ``thrust`` (N,) and ``setpoints`` (N, 4) are the tick's setpoints, ``winds`` (N, 3) the
    held F_G^d; ``pd_on`` False: no setpoints yet (no thrust, no torque, the attitude held
    as its own setpoint). ``plant`` = (constants of :func:`plant_constants`, physics step s,
    physics steps per attitude step, ideal attitude), ``pd`` = (K_p, K_d, torque limits).
    ``with_metrics``: account each step in ``sums`` (the arrays of
    :attr:`MissionMetrics.step_sums`) from ``geometry`` (:attr:`MissionMetrics.geometry`)
    and the rows' active waypoint index and detection count (fixed during the call). A
    row's running metrics live in scalars through its steps (:func:`_open_row`). ``record``
    (S, N, 17) and ``torques`` (S, N, 3), when not empty, receive each step's true state
    and torque command. ``odometry_noise`` (N, S, 6), when not empty, is what the PD's input
    adds at row i's step n (:class:`quad_sim.measurement.OdometryNoise`): the attitude it
    reads is turned by the rotation vector [:3] (:func:`quad_sim.measurement.perturbed_attitude`),
    [3:] is added to the body rates; empty: the PD reads the true state. The metrics account
    the true state.
    """
    constants, step_s, substeps, ideal = plant
    kp, kd, limits = pd
    torque = np.zeros(3)
    cmd = np.empty(4)
    held = np.empty(4)
    reach = np.empty(geometry[0].shape[0])   # each segment's distance at a row's first step
    origin = np.empty(3)                     # the position there
    noisy = odometry_noise.shape[0] > 0
    read_q = np.empty(4)                     # the attitude and body rates the PD reads
    read_rates = np.empty(3)
    for i in range(states.shape[0]):
        state = states[i]
        accounted = with_metrics and steps[i] > 0
        if accounted:
            tally = _open_row(i, sums, detected)
        else:
            tally = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0)
        for n in range(steps[i]):
            if accounted:
                tally = _account_step(state, n == 0, active[i], detected[i] - 1, geometry,
                                      reach, origin, tally)
            if pd_on:
                setpoint = setpoints[i]
                if noisy:
                    noise = odometry_noise[i, n]
                    perturbed_attitude(state[6:10], noise[:3], read_q)
                    for axis in range(3):
                        read_rates[axis] = state[10 + axis] + noise[3 + axis]
                    pd_torque(read_q, read_rates, setpoint, kp, kd, limits, torque)
                else:
                    pd_torque(state[6:10], state[10:13], setpoint, kp, kd, limits, torque)
                force = thrust[i]
            else:
                for axis in range(4):
                    held[axis] = state[6 + axis]
                setpoint = held
                torque[:] = 0.0
                force = 0.0
            if record.shape[0] > 0:
                record[n, i, :] = state
                torques[n, i, :] = torque
            rotor_command(force, torque[0], torque[1], torque[2], constants, cmd)
            physics_steps(state, cmd, force, winds[i], constants, step_s, substeps, ideal,
                          setpoint)
        if accounted:
            _close_row(i, tally, sums, detected)


NO_RECORD = (np.empty((0, 0, 17)), np.empty((0, 0, 3)))
"""``fly_steps``' ``record`` and ``torques`` when nothing is recorded."""
NO_ODOMETRY_NOISE = np.empty((0, 0, 6))
"""``fly_steps``' ``odometry_noise`` when the PD reads the true state."""


class FlightKernel:
    """The constants of :func:`fly_steps` for one mission, and the call itself."""

    def __init__(self, mission: MissionConfig) -> None:
        plant = mission.plant
        self.plant = (plant_constants(plant), plant.physics_step_ns * 1e-9,
                      plant.attitude_step_ns // plant.physics_step_ns, bool(plant.ideal_attitude))
        attitude = mission.attitude
        self.pd = (float(attitude.kp), float(attitude.kd),
                   np.ascontiguousarray(attitude.torque_limit, dtype=float))

    def fly(self, states: np.ndarray, steps: np.ndarray, thrust: np.ndarray,
            setpoints: np.ndarray, winds: np.ndarray, metrics=None,
            sequencer=None, pd_on: bool = True, record=NO_RECORD,
            odometry_noise: np.ndarray | None = None) -> None:
        """
        :func:`fly_steps` of ``states`` (N, 17, C order) in place.

        ``metrics`` a :class:`MissionMetrics` and ``sequencer`` the rows' waypoint sequencer (both
        None: no metrics); ``odometry_noise`` (N, S, 6) or None (the PD reads the true state).
        """
        if metrics is None:
            geometry, sums, active, detected = _NO_METRICS
        else:
            geometry, sums = metrics.geometry, metrics.step_sums
            active, detected = sequencer.active_index, sequencer.detected_count
        fly_steps(states, np.ascontiguousarray(steps, dtype=np.int64),
                  np.ascontiguousarray(thrust, dtype=float),
                  np.ascontiguousarray(setpoints, dtype=float),
                  np.ascontiguousarray(winds, dtype=float), bool(pd_on), self.plant, self.pd,
                  metrics is not None, geometry, active, detected, sums, *record,
                  NO_ODOMETRY_NOISE if odometry_noise is None
                  else np.ascontiguousarray(odometry_noise, dtype=float))


def _no_metrics() -> tuple:
    """Arguments of :func:`fly_steps` that account nothing (of the types it is compiled for)."""
    vector, count, points = np.zeros(1), np.zeros(1, dtype=np.int64), np.zeros((1, 3))
    geometry = (points, points, vector, points, points)
    sums = (vector, vector, vector, vector, vector, count, points, points)
    return geometry, sums, count, count


_NO_METRICS = _no_metrics()


def _refresh_stale_cache() -> None:
    """
    Drop :func:`fly_steps`' cached machine code when a file it composes has changed.

    numba keys a cache entry on the file of the function alone, so an edited plant or PD
    would otherwise keep flying in the batch in its old, cached form. The digest of the
    composed files is kept next to the cache; when it differs, the cache index is flushed
    (``Cache.flush``) and the next call compiles.
    """
    sources = (quad_sim.fast_plant.__file__, smc_guidance.compiled_pd.__file__,
               quad_sim.measurement.__file__)
    digest = hashlib.sha256(b''.join(Path(f).read_bytes() for f in sources)).hexdigest()
    cache = fly_steps._cache   # numba's per-function Cache (no public accessor)
    stamp = Path(cache.cache_path) / 'fly_steps.sources.sha256'
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    cache.flush()
    try:
        stamp.write_text(digest)
    except OSError:   # a read-only cache: numba then compiles in memory every time anyway
        pass


_refresh_stale_cache()
