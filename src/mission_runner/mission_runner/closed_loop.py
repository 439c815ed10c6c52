"""
The mission as one process: plant, waypoint manager, SMC guidance and attitude PD in lockstep.

This fixes the order of operations the ROS node graph reproduces across processes. At
attitude step n, sim time t_n = n * attitude_step (integer ns):

1. the plant's state at t_n is the measurement (``/quad/pose``, ``/quad/twist``); when t_n
   is a whole multiple of the wind period, a new wind force F_G^d is drawn and held (the
   plant's ``wind_model``, seeded by ``np.random.default_rng(seed)``);
2. when t_n is a guidance tick (a whole multiple of T, tick k = t_n / T), the waypoint
   manager judges that state (eq. 19) and the guidance computes its setpoints from the same
   state and the active waypoint (eqs. 12-23, Section 3.5);
3. the attitude PD turns the latest setpoints and the state into thrust and torques;
4. the rotor allocation gives rotor speed commands and the plant integrates to t_{n+1}
   (both in :class:`quad_sim.fast_plant.FastQuadrotor`, the simulator node's plant).

``setpoint_delay_steps`` d > 0 models the latency of real-time mode: the setpoints of tick k
reach the PD d attitude steps late (first applied at t_k + d * attitude_step); before the first
setpoints arrive the vehicle gets no thrust and no torque, as in the real-time graph.
``scripts/latency_margin.py`` measures how much latency the law tolerates.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from mission_runner.mission_config import MissionConfig
import numpy as np
from quad_sim.fast_plant import FastQuadrotor
from quad_sim.wind import plant_wind
from smc_guidance.attitude_pd import AttitudePD
from smc_guidance.guidance_factory import make_guidance
from smc_guidance.guidance_law import GuidanceCommand, SmcGuidance
from waypoint_manager.waypoint_sequence import WaypointSequencer


@dataclass
class FlightHistory:
    """Time history of a flight: per attitude step (``step_*``) and per guidance tick."""

    step: dict[str, list] = field(default_factory=dict)
    tick: dict[str, list] = field(default_factory=dict)

    def add(self, table: dict[str, list], **values) -> None:
        for name, value in values.items():
            table.setdefault(name, []).append(np.copy(value))

    def arrays(self) -> dict[str, np.ndarray]:
        """Flat name -> array mapping (``step_position``, ``tick_sliding_surface``, ...)."""
        out = {f'step_{k}': np.array(v) for k, v in self.step.items()}
        out.update({f'tick_{k}': np.array(v) for k, v in self.tick.items()})
        return out


class ClosedLoop:
    """Composes the four cores exactly as the node graph does (module docstring)."""

    def __init__(self, mission: MissionConfig, setpoint_delay_steps: int = 0) -> None:
        self.mission = mission
        self.setpoint_delay_ns = int(setpoint_delay_steps) * mission.plant.attitude_step_ns
        plant = mission.plant
        self.quad = FastQuadrotor(plant)
        self.wind = plant_wind(plant, np.random.default_rng(plant.seed))
        self.sequencer = WaypointSequencer(mission.waypoints)
        self.guidance = (SmcGuidance(mission.guidance) if mission.guidance_setup is None
                         else make_guidance(mission.guidance_setup))
        self.attitude = AttitudePD(mission.attitude)
        self.history = FlightHistory()
        self.time_ns = 0
        self.wind_force = np.zeros(3)
        self.applied: GuidanceCommand | None = None   # the latest the PD holds
        self.in_flight: deque[tuple[int, GuidanceCommand]] = deque()  # (applied from, command)

    def step(self) -> None:
        """One attitude step: measure, (tick: judge and guide), PD, allocate, integrate."""
        plant = self.mission.plant
        t_ns = self.time_ns
        position, velocity = self.quad.position, self.quad.velocity
        attitude, rates = self.quad.quaternion, self.quad.body_rates
        if t_ns % plant.wind_period_ns == 0:
            self.wind_force = self.wind.sample()
        if t_ns % self.mission.sampling_period_ns == 0:
            k = t_ns // self.mission.sampling_period_ns
            self.sequencer.judge(k, position, velocity)
            command = self.guidance.update(k, position, velocity,
                                           self.sequencer.active_waypoint)
            self._record_tick(t_ns, command)
            self.in_flight.append((t_ns + self.setpoint_delay_ns, command))
        while self.in_flight and self.in_flight[0][0] <= t_ns:
            self.applied = self.in_flight.popleft()[1]
        if self.applied is None:
            thrust, torque, setpoint = 0.0, np.zeros(3), attitude
        else:
            setpoint = self.applied.attitude
            torque = self.attitude.torque(attitude, rates, setpoint)
            thrust = self.applied.thrust
        self.history.add(self.history.step, time_ns=t_ns, position=position, velocity=velocity,
                         quaternion=attitude, body_rates=rates,
                         rotor_speeds=self.quad.rotor_speeds, wind_force=self.wind_force,
                         thrust_command=thrust, torque_command=torque)
        self.quad.advance(thrust, torque, self.wind_force, plant.attitude_step_ns, setpoint)
        self.time_ns = t_ns + plant.attitude_step_ns

    def _record_tick(self, t_ns: int, c: GuidanceCommand) -> None:
        self.history.add(self.history.tick, time_ns=t_ns, k=c.k,
                         active_index=self.sequencer.active_index,
                         active_waypoint=self.sequencer.active_waypoint,
                         sliding_surface=c.sliding_surface,
                         reaching_reference=c.reaching_reference,
                         control_input=c.control_input,
                         applied_control_input=c.applied_control_input, force=c.force,
                         thrust=c.thrust, attitude_setpoint=c.attitude,
                         limited=[c.limits.control_input, c.limits.tilt, c.limits.thrust])

    def run(self, max_duration: float) -> bool:
        """
        Fly until the mission completes or ``max_duration`` (s) of sim time; True if complete.

        The loop ends on the tick that completes the mission, after that tick's step.
        """
        end_ns = int(round(max_duration * 1e9))
        while self.time_ns <= end_ns:
            self.step()
            if self.sequencer.complete:
                return True
        return False
