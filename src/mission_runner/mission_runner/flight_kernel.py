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
both fly the same machine code and row i equals the single run of its seed bit for bit.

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
import smc_guidance.compiled_pd
from smc_guidance.compiled_pd import pd_torque


@njit(cache=True)
def _segment_distance2(p, start, segment, length2):
    """
    Return the square of :func:`mission_runner.batch_loop.segment_distance` (m^2).

    Of one position, before its square root.
    """
    rx, ry, rz = p[0] - start[0], p[1] - start[1], p[2] - start[2]
    along = ((rx * segment[0] + ry * segment[1]) + rz * segment[2]) / length2
    along = min(max(along, 0.0), 1.0)
    dx, dy, dz = rx - along * segment[0], ry - along * segment[1], rz - along * segment[2]
    return (dx * dx + dy * dy) + dz * dz


@njit(cache=True)
def _account_step(i, p, q, active, detected, geometry, sums):
    """
    One step's per-step metrics of row ``i`` (``batch_loop`` docstring).

    Cross-track and distance to the polyline (max and sum of squares), overshoot, tilt, last
    position.

    The nearest segment is found on the squared distances: the square root is monotonic
    and correctly rounded, so the root of the least square is the least root.
    """
    starts, segments, length2, directions, waypoints = geometry
    cross_max, cross_sum2, path_max, path_sum2, max_tilt, steps, overshoot, final = sums
    j = active[i]
    distance2 = _segment_distance2(p, starts[j], segments[j], length2[j])
    nearest2 = distance2
    for m in range(starts.shape[0]):
        if m != j:
            nearest2 = min(nearest2, _segment_distance2(p, starts[m], segments[m], length2[m]))
    distance = math.sqrt(distance2)
    cross_max[i] = max(cross_max[i], distance)
    cross_sum2[i] += distance * distance
    nearest = math.sqrt(nearest2)
    path_max[i] = max(path_max[i], nearest)
    path_sum2[i] += nearest * nearest
    last = detected[i] - 1
    if last >= 0:
        w, e = waypoints[last], directions[last]
        excess = ((p[0] - w[0]) * e[0] + (p[1] - w[1]) * e[1]) + (p[2] - w[2]) * e[2]
        overshoot[i, last] = max(overshoot[i, last], excess)
    tilt = 2.0 * math.atan2(math.hypot(q[0], q[1]), math.hypot(q[2], q[3]))
    max_tilt[i] = max(max_tilt[i], tilt)
    steps[i] += 1
    for axis in range(3):
        final[i, axis] = p[axis]


@njit(cache=True)
def fly_steps(states, steps, thrust, setpoints, winds, pd_on, plant, pd, with_metrics,
              geometry, active, detected, sums, record, torques):
    """
    Fly row i of ``states`` (N, 17) ``steps[i]`` attitude steps, in place.

    ``thrust`` (N,) and ``setpoints`` (N, 4) are the tick's setpoints, ``winds`` (N, 3) the
    held F_G^d; ``pd_on`` False: no setpoints yet (no thrust, no torque, the attitude held
    as its own setpoint). ``plant`` = (constants of :func:`plant_constants`, physics step s,
    physics steps per attitude step, ideal attitude), ``pd`` = (K_p, K_d, torque limits).
    ``with_metrics``: account each step in ``sums`` (the arrays of
    :attr:`MissionMetrics.step_sums`) from ``geometry`` (:attr:`MissionMetrics.geometry`)
    and the rows' active waypoint index and detection count. ``record`` (S, N, 17) and
    ``torques`` (S, N, 3), when not empty, receive each step's measured state and torque
    command.
    """
    constants, step_s, substeps, ideal = plant
    kp, kd, limits = pd
    torque = np.zeros(3)
    cmd = np.empty(4)
    held = np.empty(4)
    for i in range(states.shape[0]):
        state = states[i]
        for n in range(steps[i]):
            if with_metrics:
                _account_step(i, state[0:3], state[6:10], active, detected, geometry, sums)
            if pd_on:
                setpoint = setpoints[i]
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


NO_RECORD = (np.empty((0, 0, 17)), np.empty((0, 0, 3)))
"""``fly_steps``' ``record`` and ``torques`` when nothing is recorded."""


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
            sequencer=None, pd_on: bool = True, record=NO_RECORD) -> None:
        """
        :func:`fly_steps` of ``states`` (N, 17, C order) in place.

        ``metrics`` a :class:`MissionMetrics` and ``sequencer`` the rows' waypoint sequencer (both
        None: no metrics).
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
                  metrics is not None, geometry, active, detected, sums, *record)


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
    sources = (quad_sim.fast_plant.__file__, smc_guidance.compiled_pd.__file__)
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
