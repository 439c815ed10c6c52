"""
The mission as one process: plant, waypoint manager, SMC guidance and attitude PD in lockstep.

This fixes the order of operations the ROS node graph reproduces across processes. At
attitude step n, sim time t_n = n * attitude_step (integer ns):

1. when t_n is an observation time (a whole multiple of the observation period), the
   plant's state at t_n is observed (``/quad/pose``, ``/quad/twist``: the true state, or with
   the noise, bias and delay of :class:`quad_sim.measurement.StateMeasurement` when the
   plant's measurement options are on); when t_n is a whole multiple of the wind period, a
   new wind force F_G^d is drawn and held (the plant's ``wind_model``, seeded by
   ``np.random.default_rng(seed)``);
2. when t_n is a guidance tick (a whole multiple of T, tick k = t_n / T), the waypoint
   manager judges the observed state (eq. 19) and the guidance computes its setpoints from
   the same observation and the active waypoint (eqs. 12-23, Section 3.5);
3. the attitude PD turns the latest setpoints and the state it reads (``/quad/odometry``:
   the true attitude and body rates, or with :class:`quad_sim.measurement.OdometryNoise`)
   into thrust and torques;
4. the rotor allocation gives rotor speed commands and the plant integrates to t_{n+1}.

The history (:class:`FlightHistory`) holds the true state of every step (``step_position``
...) and what was read: ``step_measured_quaternion`` and ``step_measured_body_rates`` (the
PD's input), ``tick_measured_position`` and ``tick_measured_velocity`` (the guidance's);
with the measurement off they equal the true values.

Steps 3-4 are the compiled kernel of :mod:`mission_runner.flight_kernel` (the node's PD and
the simulator node's plant, composed), which :meth:`ClosedLoop.run` calls once per stretch
of steps between two events (guidance tick, wind time, a delayed setpoint's arrival, and an
observation when the measurement model is on); the batch loop flies the same kernel, so a
batch row equals this loop's flight bit for bit.

``setpoint_delay_steps`` d > 0 models the latency of real-time mode: the setpoints of tick k
reach the PD d attitude steps late (first applied at t_k + d * attitude_step); before the first
setpoints arrive the vehicle gets no thrust and no torque, as in the real-time graph.
``scripts/latency_margin.py`` measures how much latency the law tolerates.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from mission_runner.flight_kernel import FlightKernel
from mission_runner.mission_config import MissionConfig
import numpy as np
from quad_sim.measurement import OdometryNoise, read_odometry, StateMeasurement
from quad_sim.quadrotor import (
    BODY_RATES, initial_state, POSITION, QUATERNION, ROTOR_SPEEDS, VELOCITY)
from quad_sim.wind import plant_wind
from smc_guidance.guidance_factory import make_guidance
from smc_guidance.guidance_law import GuidanceCommand, SmcGuidance
from waypoint_manager.waypoint_sequence import WaypointSequencer


class _Block:
    """Consecutive entries of one value in a :class:`FlightHistory` table (axis 0)."""

    __slots__ = ('values',)

    def __init__(self, values: np.ndarray) -> None:
        self.values = values


@dataclass
class FlightHistory:
    """
    Time history of a flight: per attitude step (``step_*``) and per guidance tick.

    Entries are appended one at a time (:meth:`add`) or as a run of consecutive steps at
    once (:meth:`extend`); :meth:`arrays` joins them.
    """

    step: dict[str, list] = field(default_factory=dict)
    tick: dict[str, list] = field(default_factory=dict)

    def add(self, table: dict[str, list], **values) -> None:
        """Append one entry of each named value to ``table``."""
        for name, value in values.items():
            table.setdefault(name, []).append(np.copy(value))

    def extend(self, table: dict[str, list], **blocks) -> None:
        """Append the entries of each named block (axis 0: consecutive entries) to ``table``."""
        for name, block in blocks.items():
            table.setdefault(name, []).append(_Block(np.asarray(block)))

    def last(self, table: dict[str, list], name: str) -> np.ndarray:
        """Return the latest entry of ``name`` in ``table``."""
        entry = table[name][-1]
        return entry.values[-1] if isinstance(entry, _Block) else entry

    def arrays(self) -> dict[str, np.ndarray]:
        """Flat name -> array mapping (``step_position``, ``tick_sliding_surface``, ...)."""
        def joined(entries: list) -> np.ndarray:
            return np.concatenate([e.values if isinstance(e, _Block) else np.asarray(e)[None]
                                   for e in entries])

        out = {f'step_{k}': joined(v) for k, v in self.step.items()}
        out.update({f'tick_{k}': joined(v) for k, v in self.tick.items()})
        return out


class ClosedLoop:
    """Composes the four cores exactly as the node graph does (module docstring)."""

    def __init__(self, mission: MissionConfig, setpoint_delay_steps: int = 0) -> None:
        self.mission = mission
        self.setpoint_delay_ns = int(setpoint_delay_steps) * mission.plant.attitude_step_ns
        plant = mission.plant
        self.flight = FlightKernel(mission)
        self.state = initial_state(plant)[None].copy()   # (1, 17): the kernel's one row
        self.wind = plant_wind(plant, np.random.default_rng(plant.seed))
        self.sequencer = WaypointSequencer(mission.waypoints)
        self.guidance = (SmcGuidance(mission.guidance) if mission.guidance_setup is None
                         else make_guidance(mission.guidance_setup))
        self.history = FlightHistory()
        self.time_ns = 0
        self.wind_force = np.zeros(3)
        self.applied: GuidanceCommand | None = None   # the latest the PD holds
        self.in_flight: deque[tuple[int, GuidanceCommand]] = deque()  # (applied from, command)
        measured = mission.measurement
        self.observation_ns = mission.observation_ns
        self.measurement = (StateMeasurement(measured, self.observation_ns, [plant.seed])
                            if measured.observation_on else None)
        self.odometry_noise = (OdometryNoise(measured, [plant.seed]) if measured.odometry_on
                               else None)
        self.observed: tuple[np.ndarray, np.ndarray] | None = None   # latest /quad/pose, twist

    def step(self) -> None:
        """One attitude step: measure, (tick: judge and guide), PD, allocate, integrate."""
        self._fly(1)

    def _fly(self, steps: int) -> None:
        """
        Fly ``steps`` attitude steps from now.

        Only the first at a tick, wind time, observation or setpoint arrival (:meth:`run` cuts
        there). Observe, judge and guide, then the compiled steps (PD, allocation, plant) with
        each step's state recorded.
        """
        plant = self.mission.plant
        t_ns = self.time_ns
        state = self.state[0]
        if t_ns % self.observation_ns == 0:
            self.observed = self._observe(state)
        if t_ns % plant.wind_period_ns == 0:
            self.wind_force = self.wind.sample()
        if t_ns % self.mission.sampling_period_ns == 0:
            k = t_ns // self.mission.sampling_period_ns
            position, velocity = self.observed
            self.sequencer.judge(k, position, velocity)
            command = self.guidance.update(k, position, velocity,
                                           self.sequencer.active_waypoint)
            self._record_tick(t_ns, command)
            self.in_flight.append((t_ns + self.setpoint_delay_ns, command))
            if self.sequencer.complete:
                steps = 1   # the completing tick's step is the flight's last
        while self.in_flight and self.in_flight[0][0] <= t_ns:
            self.applied = self.in_flight.popleft()[1]
        if self.in_flight:   # the stretch ends where the next setpoints arrive
            steps = min(steps, -(-(self.in_flight[0][0] - t_ns) // plant.attitude_step_ns))
        record = (np.empty((steps, 1, 17)), np.empty((steps, 1, 3)))
        applied = self.applied
        thrust = 0.0 if applied is None else applied.thrust
        setpoint = state[QUATERNION] if applied is None else applied.attitude
        noise = (None if self.odometry_noise is None
                 else self.odometry_noise.draw(np.array([steps])))
        self.flight.fly(self.state, np.array([steps]), np.array([thrust]), setpoint[None],
                        self.wind_force[None], pd_on=applied is not None, record=record,
                        odometry_noise=noise)
        states, torques = record[0][:, 0], record[1][:, 0]
        read_q, read_rates = states[:, QUATERNION], states[:, BODY_RATES]   # the PD's input
        if noise is not None:
            read_q, read_rates = read_odometry(read_q, read_rates, noise[0])
        self.history.extend(
            self.history.step,
            time_ns=t_ns + np.arange(steps, dtype=np.int64) * plant.attitude_step_ns,
            position=states[:, POSITION], velocity=states[:, VELOCITY],
            quaternion=states[:, QUATERNION], body_rates=states[:, BODY_RATES],
            measured_quaternion=read_q, measured_body_rates=read_rates,
            rotor_speeds=states[:, ROTOR_SPEEDS],
            wind_force=np.tile(self.wind_force, (steps, 1)),
            thrust_command=np.full(steps, float(thrust)), torque_command=torques)
        self.time_ns = t_ns + steps * plant.attitude_step_ns

    def _observe(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the position and velocity ``/quad/pose`` and ``/quad/twist`` carry now."""
        position, velocity = state[POSITION].copy(), state[VELOCITY].copy()
        if self.measurement is None:
            return position, velocity
        observed = self.measurement.observe(position[None], velocity[None],
                                            state[QUATERNION][None], state[BODY_RATES][None])
        return observed[0][0], observed[1][0]

    def _record_tick(self, t_ns: int, c: GuidanceCommand) -> None:
        position, velocity = self.observed
        self.history.add(self.history.tick, time_ns=t_ns, k=c.k,
                         measured_position=position, measured_velocity=velocity,
                         active_index=self.sequencer.active_index,
                         active_waypoint=self.sequencer.active_waypoint,
                         sliding_surface=c.sliding_surface,
                         reaching_reference=c.reaching_reference,
                         control_input=c.control_input,
                         applied_control_input=c.applied_control_input, force=c.force,
                         thrust=c.thrust, attitude_setpoint=c.attitude,
                         limited=[c.limits.control_input, c.limits.tilt, c.limits.thrust])

    def _event_periods(self) -> tuple[int, ...]:
        """Return the periods (ns) at whose multiples a stretch ends: ticks, wind, observations."""
        periods = (self.mission.sampling_period_ns, self.mission.plant.wind_period_ns)
        return periods if self.measurement is None else periods + (self.observation_ns,)

    def run(self, max_duration: float) -> bool:
        """
        Fly until the mission completes or ``max_duration`` (s) of sim time; True if complete.

        The loop ends on the tick that completes the mission, after that tick's step. The
        steps run in stretches from one event (tick, wind time, observation, setpoint arrival)
        to the next.
        """
        end_ns = int(round(max_duration * 1e9))
        plant = self.mission.plant
        step_ns = plant.attitude_step_ns
        while self.time_ns <= end_ns:
            t_ns = self.time_ns
            events = [(t_ns // p + 1) * p for p in self._event_periods()]
            steps = min(-(-(min(events) - t_ns) // step_ns), (end_ns - t_ns) // step_ns + 1)
            self._fly(steps)
            if self.sequencer.complete:
                return True
        return False
