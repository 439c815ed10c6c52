"""
N missions at once: the loop of :mod:`mission_runner.closed_loop`, vectorised over wind seeds.

:class:`BatchClosedLoop` flies N copies of one mission, mission i with its own wind drawn
from ``np.random.default_rng(seeds[i])``, in arrays of shape (N, ...). It composes the
batched forms of the same cores
(:class:`waypoint_manager.waypoint_sequence.WaypointSequencerBatch`,
:class:`smc_guidance.guidance_law.SmcGuidanceBatch`) and the compiled attitude PD and plant
in ClosedLoop's order and at its rates
(1 kHz RK4 plant, attitude steps at ``attitude_rate``, guidance ticks every T). At attitude step n,
t_n = n * attitude_step (integer ns):

1. at an observation time every mission's state is observed (the true state, or with the
   plant's measurement noise, bias and delay: :class:`quad_sim.measurement.StateMeasurement`,
   mission i from its own generators of seed ``seeds[i]``); when t_n is a whole multiple of
   the wind period, each unfinished mission draws its next wind force from its own wind
   model;
2. at a guidance tick (k = t_n / T) the waypoint sequencer judges every observed state
   (eq. 19) and the guidance computes every mission's setpoints (eqs. 12-23, Section 3.5);
3. the attitude PD turns the setpoints and the attitude it reads (with the odometry noise
   of :class:`quad_sim.measurement.OdometryNoise` when on) into thrust and torques, the
   allocation into rotor speeds, and every plant integrates to t_{n+1}.

Steps 1-2 run in Python at the ticks and wind times, on every row at once (numpy); step 3
runs, with the default ``kernel='compiled'``, as one call of
:func:`mission_runner.flight_kernel.fly_steps` per stretch of steps between two such events
(:meth:`BatchClosedLoop.run`): the compiled PD of :mod:`smc_guidance.compiled_pd`, the
simulator node's compiled plant (:mod:`quad_sim.fast_plant`: allocation, motor lag, RK4,
ground) and the per-step metrics, for every row. :class:`ClosedLoop` (the offline runner)
flies the same kernel with one row, so row i equals ``ClosedLoop`` flown with
``seed = seeds[i]`` bit for bit (tested: positions at every step, detection and completion
ticks). ``kernel='numpy'`` keeps the former path (every step in numpy calls on the batch:
:class:`quad_sim.quadrotor.QuadrotorBatch`, the broadcasting
:class:`~smc_guidance.attitude_pd.AttitudePD` and
:class:`~quad_sim.rotor_allocation.RotorAllocation`), the reference the compiled rows are
tested against (tolerance 0 on the states, 1e-12 on the metrics). Each mission's wind forces
are drawn in blocks from its own generator (:class:`quad_sim.wind.WindBatch`), the same
stream its single run draws one by one. A mission is finished once it completes (at the
end of the step of its completing tick, where a single run stops) or when ``max_duration``
runs out; from then on its metrics are frozen, its wind is no longer drawn and the compiled
kernel no longer integrates it. Once half the rows in the arrays are finished, they are
dropped from every array (each batched core's ``keep(rows)``). Rows are independent, so
dropping some changes no other.

The public interface (what :mod:`mission_runner.monte_carlo` and a study runner call):
``BatchClosedLoop(mission, seeds, guidance=None, kernel='compiled')``, ``run(max_duration)``
and ``results()``; ``step()`` flies one attitude step (tests, probes).

Another guidance law: pass ``guidance=`` an object for the N missions with
``update(k, positions, velocities, waypoints)`` (each (N, 3): m, m/s, m; called once per
tick with every row) returning a command with ``force`` (N, 3) F_bar (N) and
``control_input`` (N, 3) u (m/s^2, eq. 5's, before any limit), and either ``thrust`` (N,)
and ``attitude`` (N, 4) or neither (then both come from ``force`` through
:func:`smc_guidance.thrust_attitude.thrust_and_attitude` at the configured
``yaw_reference``, as the single laws do). With a ``keep(rows)`` method (keep only those
rows, in that order) the loop drops finished missions from it too; without one, the loop
keeps every row to the end (finished ones hovering, frozen).
``smc_guidance.cascaded_pid.BatchedCascadedPid`` has the ``update`` interface.

Metrics (:class:`MissionMetrics`) are accumulated in the loop, per mission, over its flight:
the attitude steps t_n = 0 .. t_end (t_end = its completing tick, or the last step within
``max_duration``) and the ticks k = 0 .. k_end among them. The definitions (also those of
``mission_analysis.metrics`` computed from one flight's record):

- ``completed``: complete (waypoint manager) within ``max_duration``; ``mission_time_s`` =
  complete tick * T (NaN if not); ``detection_time_s`` (q) = k_j T (NaN: not detected).
- ``final_hover_error_m``: |r(t_end) - w_q|, the last step's position.
- cross-track, per step: the distance from r to the active segment, from the previous
  waypoint (w_0 = the start position) to the active one w_j (the waypoint active after
  judging the latest tick <= t_n), closest point clamped to the segment;
  ``cross_track_max_m`` its maximum and ``cross_track_rms_m`` = sqrt(mean of its squares)
  over the flight's steps. By this definition the maximum is about lambda: on the tick
  that detects w_j the vehicle is up to lambda from w_j, the start of the new segment.
- ``path_deviation_max_m``, ``path_deviation_rms_m``: the same with the distance from r to
  the nearest point of the whole polyline w_0 w_1 ... w_q (the path Fig. 3 draws),
  whichever segment that is: the corner the detection sphere cuts is not counted.
- ``overshoot_m`` (q): for w_j, max(0, max (r - w_j) . e_j) over the steps from its detection
  tick k_j (inclusive) to the next detection tick k_{j+1} (exclusive; to t_end for w_q), e_j
  the unit direction of w_j's incoming segment (from w_{j-1}, or the start for w_1); NaN if
  w_j is not detected. ``overshoot_max_m``: the largest over the detected waypoints.
- band, per tick and axis i: a reaching phase starts at tick 0 and at each tick where the
  active waypoint changes (k_start, with s_0 = s there); the ticks where s_bar^i = 0 by
  eq. 21 (k >= k_start + tau^i, or s_0^i = 0) count; s_k = (r_k - w_j) + v_k (eq. 12,
  computed from the observed state, what the guidance read, so any guidance law can be
  judged by it; for the SMC it is its own s_k, bit for bit; with the measurement options on
  it is the measured s_k); ``band_fraction`` (3) = the fraction of counted ticks with
  |s_k^i| <= delta_d^i (eq. 18, from the guidance's design bounds) and ``band_ratio_max``
  (3) = max |s_k^i| / delta_d^i over them (NaN: no tick counted).
  ``band_fraction_true`` and ``band_ratio_max_true`` (3): the same over the same ticks for
  s_k of the true state at the tick, (r_k - w_j) + v_k with the true r_k, v_k (equal to
  the two above with the measurement off). The path metrics above are on the true path;
  the detections and completion are the waypoint sequencer's, on what it read.
- ``max_tilt_deg``: max over steps of the vehicle's tilt, the angle between its body z axis
  and the world z axis, 2 atan2(sqrt(q_x^2 + q_y^2), sqrt(q_z^2 + q_w^2)), in degrees.
- ``thrust_min_n``, ``thrust_max_n``: min and max over ticks of the thrust setpoint
  |F_bar| (N), after any configured limit.
- ``u_total_variation`` (3): sum over consecutive ticks of |u_{k+1}^i - u_k^i| (m/s^2), u
  the control input of eq. 23 (before any limit: what ``/guidance/control_input`` carries).
- ``control_effort``: sum over ticks of |u_k|^2 T (m^2/s^3).
"""

from __future__ import annotations

from typing import Any, Sequence

from mission_runner.flight_kernel import FlightKernel
from mission_runner.mission_config import MissionConfig
import numpy as np
from quad_common.vectors import dot_last, norm_last, split_last
from quad_sim.measurement import OdometryNoise, read_odometry, StateMeasurement
from quad_sim.quadrotor import (
    BODY_RATES, initial_state, POSITION, QuadrotorBatch, QUATERNION, VELOCITY)
from quad_sim.rotor_allocation import RotorAllocation
from quad_sim.wind import WindBatch
from smc_guidance.attitude_pd import AttitudePD
from smc_guidance.guidance_law import SmcGuidanceBatch
from smc_guidance.sliding_mode import (
    DiscreteModel, DisturbanceBounds, reference_state, sliding_variable)
from smc_guidance.thrust_attitude import thrust_and_attitude
from waypoint_manager.waypoint_sequence import WaypointSequencerBatch

KERNELS = ('compiled', 'numpy')
"""The ways :class:`BatchClosedLoop` flies the attitude steps (its ``kernel`` argument)."""
SCALAR_METRICS: dict[str, str] = {
    'mission_time_s': 's',
    'final_hover_error_m': 'm',
    'cross_track_max_m': 'm',
    'cross_track_rms_m': 'm',
    'path_deviation_max_m': 'm',
    'path_deviation_rms_m': 'm',
    'overshoot_max_m': 'm',
    'max_tilt_deg': 'deg',
    'thrust_min_n': 'N',
    'thrust_max_n': 'N',
    'control_effort': 'm^2/s^3',
}
"""Per-mission scalar metrics (name -> unit); the per-axis and per-waypoint ones are below."""
AXIS_METRICS: dict[str, str] = {
    'band_fraction': '-',
    'band_ratio_max': '-',
    'band_fraction_true': '-',
    'band_ratio_max_true': '-',
    'u_total_variation': 'm/s^2',
}
WAYPOINT_METRICS: dict[str, str] = {
    'detection_time_s': 's',
    'overshoot_m': 'm',
}


def segment_distance(position: np.ndarray, start: np.ndarray, segment: np.ndarray,
                     length2: np.ndarray | float) -> np.ndarray:
    """
    Distance (m) from ``position`` to the segment ``start`` .. ``start + segment``.

    The closest point is the projection, clamped to the segment; (..., 3) arrays, ``length2``
    = |segment|^2 (> 0).
    """
    relative = position - start
    along = np.clip(dot_last(relative, segment) / length2, 0.0, 1.0)
    return norm_last(relative - np.asarray(along)[..., None] * segment)


class MissionMetrics:
    """Running per-mission metrics of a batch (definitions: module docstring)."""

    PER_MISSION = ('steps', 'cross_track_max', 'cross_track_sum2', 'path_deviation_max',
                   'path_deviation_sum2', 'overshoot', 'max_tilt', 'final_position', 'ticks',
                   'phase_start', 'phase_s_0', '_previous_active', 'band_ticks', 'band_inside',
                   'band_ratio', 'band_inside_true', 'band_ratio_true', 'thrust_min',
                   'thrust_max', 'previous_u', 'u_variation', 'effort')

    def __init__(self, mission: MissionConfig, n: int) -> None:
        waypoints = mission.waypoints.waypoints
        q = len(waypoints)
        starts = np.vstack([np.asarray(mission.plant.initial_position, dtype=float)[None],
                            waypoints[:-1]])
        self._segment_start = starts                          # (q, 3) w_{j-1}, w_0 = start
        self._segment = waypoints - starts                    # (q, 3) w_j - w_{j-1}
        self._segment_length2 = dot_last(self._segment, self._segment)  # (q,)
        self._direction = self._segment / np.sqrt(self._segment_length2)[:, None]
        self._waypoints = waypoints
        # the same for the compiled kernel: starts, segments, squared lengths, directions, w_j
        self.geometry = tuple(np.array(a, dtype=float, order='C') for a in (
            starts, self._segment, self._segment_length2, self._direction, waypoints))
        model = DiscreteModel.zoh(mission.guidance.sampling_time)
        bounds = DisturbanceBounds.from_forces(
            mission.guidance.disturbance_force_min, mission.guidance.disturbance_force_max,
            mission.guidance.mass, model)
        self.delta_d = bounds.delta_d
        self._tau = np.asarray(mission.guidance.convergence_steps, dtype=np.int64)
        self._period_s = mission.guidance.sampling_time
        self.n = n
        self.steps = np.zeros(n, dtype=np.int64)
        self.cross_track_max = np.zeros(n)
        self.cross_track_sum2 = np.zeros(n)
        self.path_deviation_max = np.zeros(n)
        self.path_deviation_sum2 = np.zeros(n)
        self.overshoot = np.zeros((n, q))
        self.max_tilt = np.zeros(n)
        self.final_position = np.zeros((n, 3))
        self.ticks = np.zeros(n, dtype=np.int64)
        self.phase_start = np.zeros(n, dtype=np.int64)
        self.phase_s_0 = np.zeros((n, 3))
        self._previous_active = np.full(n, -1, dtype=np.int64)
        self.band_ticks = np.zeros((n, 3), dtype=np.int64)
        self.band_inside = np.zeros((n, 3), dtype=np.int64)
        self.band_ratio = np.zeros((n, 3))
        self.band_inside_true = np.zeros((n, 3), dtype=np.int64)
        self.band_ratio_true = np.zeros((n, 3))
        self.thrust_min = np.full(n, np.inf)
        self.thrust_max = np.full(n, -np.inf)
        self.previous_u = np.zeros((n, 3))
        self.u_variation = np.zeros((n, 3))
        self.effort = np.zeros(n)

    @property
    def step_sums(self) -> tuple[np.ndarray, ...]:
        """
        Return the per-step accumulators that the compiled kernel updates in place.

        The arrays themselves, in :func:`mission_runner.flight_kernel.fly_steps`' order.
        """
        return (self.cross_track_max, self.cross_track_sum2, self.path_deviation_max,
                self.path_deviation_sum2, self.max_tilt, self.steps, self.overshoot,
                self.final_position)

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the missions ``rows`` (indices, in their order)."""
        rows = np.asarray(rows, dtype=np.intp)
        for name in self.PER_MISSION:
            setattr(self, name, getattr(self, name)[rows])
        self.n = len(rows)

    def tick(self, live: np.ndarray, k: int, positions: np.ndarray, velocities: np.ndarray,
             active_index: np.ndarray, thrust: np.ndarray, u: np.ndarray,
             true_state: tuple[np.ndarray, np.ndarray]) -> None:
        """
        Account tick ``k`` for the missions in ``live`` ((N,) bool).

        ``positions``, ``velocities``: what the guidance read; ``true_state``: the true
        positions and velocities at the tick (each (N, 3)).
        """
        new_phase = live & (active_index != self._previous_active)
        self._previous_active = np.where(live, active_index, self._previous_active)
        reference = reference_state(self._waypoints[active_index])
        s = sliding_variable(np.concatenate([positions, velocities], axis=-1), reference)
        s_true = sliding_variable(np.concatenate(true_state, axis=-1), reference)
        self.phase_start = np.where(new_phase, k, self.phase_start)
        self.phase_s_0 = np.where(new_phase[:, None], s, self.phase_s_0)
        reached = (k >= self.phase_start[:, None] + self._tau) | (self.phase_s_0 == 0.0)
        counted = live[:, None] & reached
        self.band_ticks += counted
        self.band_inside, self.band_ratio = self._band(counted, s, self.band_inside,
                                                       self.band_ratio)
        self.band_inside_true, self.band_ratio_true = self._band(
            counted, s_true, self.band_inside_true, self.band_ratio_true)
        self.thrust_min = np.where(live, np.minimum(self.thrust_min, thrust), self.thrust_min)
        self.thrust_max = np.where(live, np.maximum(self.thrust_max, thrust), self.thrust_max)
        later = (live & (self.ticks > 0))[:, None]
        self.u_variation += np.where(later, np.abs(u - self.previous_u), 0.0)
        self.previous_u = np.where(live[:, None], u, self.previous_u)
        self.effort += np.where(live, dot_last(u, u) * self._period_s, 0.0)
        self.ticks += live

    def _band(self, counted: np.ndarray, s: np.ndarray, inside: np.ndarray,
              ratio_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``inside`` and ``ratio_max`` with the ``counted`` ticks of ``s`` added."""
        magnitude = np.abs(s)
        with np.errstate(divide='ignore', invalid='ignore'):
            ratio = np.where(magnitude == 0.0, 0.0, magnitude / self.delta_d)
        return (inside + (counted & (magnitude <= self.delta_d)),
                np.where(counted, np.maximum(ratio_max, ratio), ratio_max))

    def step(self, live: np.ndarray, positions: np.ndarray, quaternions: np.ndarray,
             active_index: np.ndarray, detected_count: np.ndarray) -> None:
        """Account one attitude step's measured states for the missions in ``live``."""
        distance = segment_distance(positions, self._segment_start[active_index],
                                    self._segment[active_index],
                                    self._segment_length2[active_index])
        self.cross_track_max = np.where(live, np.maximum(self.cross_track_max, distance),
                                        self.cross_track_max)
        self.cross_track_sum2 += np.where(live, distance * distance, 0.0)
        nearest = distance
        for j in range(len(self._segment)):
            nearest = np.minimum(nearest, segment_distance(
                positions, self._segment_start[j], self._segment[j], self._segment_length2[j]))
        self.path_deviation_max = np.where(live, np.maximum(self.path_deviation_max, nearest),
                                           self.path_deviation_max)
        self.path_deviation_sum2 += np.where(live, nearest * nearest, 0.0)
        last = detected_count - 1
        passed = live & (last >= 0)
        if passed.any():
            rows = np.flatnonzero(passed)
            j = last[rows]
            excess = dot_last(positions[rows] - self._waypoints[j], self._direction[j])
            self.overshoot[rows, j] = np.maximum(self.overshoot[rows, j], excess)
        x, y, z, w = split_last(quaternions)
        tilt = 2.0 * np.arctan2(np.hypot(x, y), np.hypot(z, w))
        self.max_tilt = np.where(live, np.maximum(self.max_tilt, tilt), self.max_tilt)
        self.final_position = np.where(live[:, None], positions, self.final_position)
        self.steps += live

    def results(self, detection_ticks: np.ndarray, complete_tick: np.ndarray
                ) -> dict[str, np.ndarray]:
        """Per-mission metrics (module docstring), arrays with the mission on axis 0."""
        period = self._period_s
        completed = complete_tick >= 0
        detected = detection_ticks >= 0
        overshoot = np.where(detected, self.overshoot, np.nan)
        counted = self.band_ticks > 0
        with np.errstate(invalid='ignore'):
            band_fraction = self.band_inside / np.where(counted, self.band_ticks, 0)
            band_fraction_true = self.band_inside_true / np.where(counted, self.band_ticks, 0)
        return {
            'completed': completed,
            'complete_tick': complete_tick.copy(),
            'detection_tick': detection_ticks.copy(),
            'mission_time_s': np.where(completed, complete_tick * period, np.nan),
            'detection_time_s': np.where(detected, detection_ticks * period, np.nan),
            'final_hover_error_m': norm_last(self.final_position - self._waypoints[-1]),
            'cross_track_max_m': self.cross_track_max.copy(),
            'cross_track_rms_m': np.sqrt(self.cross_track_sum2 / np.maximum(self.steps, 1)),
            'path_deviation_max_m': self.path_deviation_max.copy(),
            'path_deviation_rms_m': np.sqrt(self.path_deviation_sum2
                                            / np.maximum(self.steps, 1)),
            'overshoot_m': overshoot,
            'overshoot_max_m': np.max(np.where(detected, self.overshoot, 0.0), axis=1),
            'band_fraction': np.where(counted, band_fraction, np.nan),
            'band_ratio_max': np.where(counted, self.band_ratio, np.nan),
            'band_fraction_true': np.where(counted, band_fraction_true, np.nan),
            'band_ratio_max_true': np.where(counted, self.band_ratio_true, np.nan),
            'max_tilt_deg': np.degrees(self.max_tilt),
            'thrust_min_n': self.thrust_min.copy(),
            'thrust_max_n': self.thrust_max.copy(),
            'u_total_variation': self.u_variation.copy(),
            'control_effort': self.effort.copy(),
            'steps': self.steps.copy(),
            'ticks': self.ticks.copy(),
        }


def default_guidance(mission: MissionConfig, n: int) -> Any:
    """Return the batched form of the controller ``mission`` selects (SMC when it selects none)."""
    setup = getattr(mission, 'guidance_setup', None)
    if setup is None:
        return SmcGuidanceBatch(mission.guidance, n)
    from smc_guidance.guidance_factory import make_batched_guidance
    return make_batched_guidance(setup, n)


class BatchClosedLoop:
    """N missions of one :class:`MissionConfig`, mission i with wind seed ``seeds[i]``."""

    def __init__(self, mission: MissionConfig, seeds: Sequence[int],
                 guidance: Any | None = None, kernel: str = 'compiled') -> None:
        """
        Set up ``len(seeds)`` missions, flown by ``guidance`` with ``kernel``.

        ``guidance``: a batched law for ``len(seeds)`` missions (module docstring); default
        the controller the mission's config chooses, as :class:`ClosedLoop` flies it
        (``smc_guidance_node.controller``: :class:`SmcGuidanceBatch` or the PID's batch).
        ``kernel`` (:data:`KERNELS`): ``compiled``, the attitude steps between two ticks in
        one call of :mod:`mission_runner.flight_kernel`, or ``numpy``, every step in numpy
        calls on the batch (the reference it is tested against).
        """
        seeds = [int(s) for s in seeds]
        if not seeds or any(s < 0 for s in seeds):
            raise ValueError(f'seeds: expected a non-empty list of integers >= 0, got {seeds}')
        if kernel not in KERNELS:
            raise ValueError(f"kernel: expected one of {', '.join(KERNELS)}, got {kernel!r}")
        self.mission = mission
        self.kernel = kernel
        self.seeds = np.array(seeds, dtype=np.int64)
        n = len(seeds)
        self.n = n
        plant = mission.plant
        if kernel == 'numpy':
            self.quads = QuadrotorBatch(plant, n)
            self.allocation = RotorAllocation(plant)
        else:
            self._flight = FlightKernel(mission)
            self._states = np.tile(initial_state(plant), (n, 1))   # (N, 17), C order
        self.winds = WindBatch(plant, seeds)
        measured = mission.measurement
        self._observation_ns = mission.observation_ns
        self.measurement = (StateMeasurement(measured, self._observation_ns, seeds)
                            if measured.observation_on else None)
        self.odometry_noise = OdometryNoise(measured, seeds) if measured.odometry_on else None
        self._observed: tuple[np.ndarray, np.ndarray] | None = None  # rows' latest pose, twist
        self.sequencer = WaypointSequencerBatch(mission.waypoints, n)
        self.guidance = default_guidance(mission, n) if guidance is None else guidance
        self.attitude = AttitudePD(mission.attitude)
        self.metrics = MissionMetrics(mission, n)
        self.time_ns = 0
        # per row of the arrays (rows shrink as finished missions are dropped):
        self.missions = np.arange(n)              # the mission (index into seeds) of each row
        self.wind_force = np.zeros((n, 3))
        self.finished = np.zeros(n, dtype=bool)   # complete, or out of time: frozen
        self.end_ns = np.full(n, -1, dtype=np.int64)  # time of each mission's last step
        self.thrust = np.zeros(n)                 # setpoints of the latest tick
        self.attitude_setpoint = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        self._measured = self.state               # the rows' states at the latest step...
        self._measured_missions = self.missions   # ...and their missions
        self._final: dict[str, np.ndarray] = {}   # results of the dropped missions
        self._can_drop = hasattr(self.guidance, 'keep')
        yaw = getattr(getattr(self.guidance, 'config', None), 'yaw_reference', None)
        self._yaw = mission.guidance.yaw_reference if yaw is None else yaw

    @property
    def state(self) -> np.ndarray:
        """Return the rows' plant states now (rows, 17), a copy."""
        return self.quads.state if self.kernel == 'numpy' else self._states.copy()

    @property
    def measured_state(self) -> np.ndarray:
        """Every mission's state (N, 17) measured at the latest step; NaN rows: dropped."""
        full = np.full((self.n, self._measured.shape[1]), np.nan)
        full[self._measured_missions] = self._measured
        return full

    def step(self) -> None:
        """One attitude step of every mission (module docstring); finished ones are frozen."""
        self._fly(1)

    def _fly(self, steps: int) -> None:
        """
        Fly ``steps`` attitude steps from now.

        The first at a tick or wind time or not, none of the others (:meth:`run` cuts there):
        the tick's work, then the steps.
        """
        plant, mission = self.mission.plant, self.mission
        t_ns = self.time_ns
        live = ~self.finished
        state = self.state
        self._measured, self._measured_missions = state, self.missions
        if t_ns % self._observation_ns == 0:
            self._observed = self._observe(state)
        if t_ns % plant.wind_period_ns == 0:
            rows = np.flatnonzero(live)
            if rows.size:
                self.wind_force[rows] = self.winds.sample(rows)
        if t_ns % mission.sampling_period_ns == 0:
            k = t_ns // mission.sampling_period_ns
            positions, velocities = self._observed
            self.sequencer.judge(k, positions, velocities)
            command = self.guidance.update(k, positions, velocities,
                                           self.sequencer.active_waypoint)
            if hasattr(command, 'attitude'):
                self.thrust, self.attitude_setpoint = command.thrust, command.attitude
            else:
                self.thrust, self.attitude_setpoint = thrust_and_attitude(command.force,
                                                                          self._yaw)
            self.metrics.tick(live, k, positions, velocities, self.sequencer.active_index,
                              self.thrust, np.asarray(command.control_input, dtype=float),
                              true_state=(state[:, POSITION], state[:, VELOCITY]))
        if self.kernel == 'numpy':
            self._numpy_step(live, state)
            row_steps = live.astype(np.int64)
        else:
            # a mission that completes at this tick flies this step only, as a single run
            row_steps = np.where(live, np.where(self.sequencer.complete, 1, steps), 0)
            self._flight.fly(self._states, row_steps, self.thrust, self.attitude_setpoint,
                             self.wind_force, self.metrics, self.sequencer,
                             odometry_noise=self._odometry_noise(row_steps))
        self.end_ns = np.where(live, t_ns + (row_steps - 1) * plant.attitude_step_ns,
                               self.end_ns)
        self.finished |= self.sequencer.complete
        self.time_ns = t_ns + steps * plant.attitude_step_ns
        done = int(self.finished.sum())
        if self._can_drop and 2 * done >= len(self.finished) and done < len(self.finished):
            self._drop_finished()

    def _observe(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the rows' positions and velocities ``/quad/pose`` and ``/quad/twist`` carry."""
        positions, velocities = state[:, POSITION], state[:, VELOCITY]
        if self.measurement is None:
            return positions, velocities
        observed = self.measurement.observe(positions, velocities, state[:, QUATERNION],
                                            state[:, BODY_RATES])
        return observed[0], observed[1]

    def _odometry_noise(self, row_steps: np.ndarray) -> np.ndarray | None:
        """Return the rows' odometry noise for their next ``row_steps``, None when it is off."""
        return None if self.odometry_noise is None else self.odometry_noise.draw(row_steps)

    def _numpy_step(self, live: np.ndarray, state: np.ndarray) -> None:
        """One attitude step in numpy calls on the whole batch (``kernel='numpy'``)."""
        quaternions, rates = state[:, QUATERNION], state[:, BODY_RATES]
        noise = self._odometry_noise(live.astype(np.int64))
        if noise is not None and noise.shape[1]:
            quaternions, rates = read_odometry(quaternions, rates, noise[:, 0])
        torque = self.attitude.torque(quaternions, rates, self.attitude_setpoint)
        rotor_command = self.allocation.rotor_speeds(self.thrust, torque)
        self.metrics.step(live, state[:, POSITION], state[:, QUATERNION],
                          self.sequencer.active_index, self.sequencer.detected_count)
        self.quads.advance(rotor_command, self.wind_force, self.mission.plant.attitude_step_ns,
                           self.thrust, self.attitude_setpoint)

    def _drop_finished(self) -> None:
        """Store the finished rows' results and take them out of every array."""
        dropped = np.flatnonzero(self.finished)
        self._store(dropped)
        rows = np.flatnonzero(~self.finished)
        for part in (self.sequencer, self.guidance, self.metrics, self.winds, self.measurement,
                     self.odometry_noise):
            if part is not None:
                part.keep(rows)
        self._observed = tuple(values[rows] for values in self._observed)
        if self.kernel == 'numpy':
            self.quads.keep(rows)
        else:
            self._states = self._states[rows]
        for name in ('missions', 'wind_force', 'finished', 'end_ns', 'thrust',
                     'attitude_setpoint'):
            setattr(self, name, getattr(self, name)[rows])

    def _store(self, rows: np.ndarray) -> None:
        """Copy the results of ``rows`` (indices into the arrays) to the final results."""
        current = self._row_results()
        for name, values in current.items():
            if name not in self._final:
                self._final[name] = np.zeros((self.n,) + values.shape[1:], dtype=values.dtype)
            self._final[name][self.missions[rows]] = values[rows]

    def _row_results(self) -> dict[str, np.ndarray]:
        out = {'seed': self.seeds[self.missions]}
        out.update(self.metrics.results(self.sequencer.detection_ticks,
                                        self.sequencer.complete_tick))
        out['end_ns'] = self.end_ns.copy()
        out['sim_time_s'] = self.end_ns / 1e9
        return out

    def run(self, max_duration: float) -> np.ndarray:
        """
        Fly until every mission completed or ``max_duration`` (s) ran out; (N,) completed.

        Each mission's flight ends as ``ClosedLoop.run``'s: on the tick that completes it,
        after that tick's step, or after the last step at or before ``max_duration``.
        """
        end_ns = int(round(max_duration * 1e9))
        plant = self.mission.plant
        step_ns = plant.attitude_step_ns
        while self.time_ns <= end_ns and not self.finished.all():
            if self.kernel == 'numpy':
                self.step()
                continue
            t_ns = self.time_ns
            periods = (self.mission.sampling_period_ns, plant.wind_period_ns)
            if self.measurement is not None:
                periods += (self._observation_ns,)
            events = [(t_ns // p + 1) * p for p in periods]
            self._fly(min(-(-(min(events) - t_ns) // step_ns), (end_ns - t_ns) // step_ns + 1))
        self.finished[:] = True
        return self.results()['completed']

    def results(self) -> dict[str, np.ndarray]:
        """
        Per-mission metrics (module docstring) in the order of ``seeds``, with ``seed``.

        ``complete_tick`` (-1: not complete), ``detection_tick`` (N, q; -1: not detected),
        ``end_ns`` and ``sim_time_s`` (the last step's time); a mission still flying reports its
        metrics so far.
        """
        self._store(np.arange(len(self.missions)))
        return {name: values.copy() for name, values in self._final.items()}
