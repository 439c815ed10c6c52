"""
``quad_sim_node``: the plant, the wind and sim time (``/clock``).

Lockstep (default): it publishes the state of step t (``/quad/odometry`` at every attitude
step, the inner loop's input; ``/quad/pose`` and ``/quad/twist`` every ``observation_rate``
period, and with them ``/quad/ground_truth``, ``/clock`` every ``clock_rate`` period,
``/quad/wind`` when the wind is redrawn) and
integrates to the next step only once it holds ``/attitude/wrench_command`` stamped t (and,
at ticks, when it is to stop on completion, ``/mission/status`` stamped t). Nothing depends
on wall-clock timing. Real-time mode (``lockstep: false``): steps at ``realtime_factor`` times
wall-clock pace with the latest wrench received. Before step 0 it waits until the nodes of
``wait_for_nodes`` are up and its publishers are matched to every subscription the graph
shows.

What it publishes is measured (:mod:`quad_sim.measurement`, every option off by default):
``/quad/pose`` and ``/quad/twist`` with the position and velocity noise, bias and delay,
``/quad/odometry`` with the attitude and body-rate noise (its position is the true one, its
linear twist the true velocity in the body frame of the attitude it reports);
``/quad/ground_truth`` is always the true state, in ``/quad/odometry``'s layout, for the bag.

Faults: a wrench or status with NaN/inf, a wrong frame or a stamp going backwards is
rejected with a throttled warning (the last valid wrench stands in for bad content). A node
of ``wait_for_nodes`` that leaves the graph, or an input lockstep waits for, is named after
``peer_timeout``; the run waits ``peer_grace_period`` (wall s) for it to come back, then
gives up: exit 3, naming it. In real-time mode the same holds for the wrench stream.
"""

from __future__ import annotations

import sys
import time
from typing import Any, Mapping

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from quad_common import topics
from quad_common.input_gate import InputGate
from quad_common.params import ConfigError
from quad_common.ros_conversions import (
    odometry_bytes, point, quaternion, read_flat, ros_time, stamp_ns, vector3)
from quad_common.ros_main import GraphNode, run_node, STEADY_CLOCK
from quad_common.ros_params import ParameterBinding
from quad_common.ros_qos import LATCHED_QOS, serves, STREAM_QOS
from quad_common.rotations import quat_conjugate, rotate
from quad_sim.fast_plant import FastQuadrotor
from quad_sim.measurement import OdometryNoise, read_odometry, StateMeasurement
from quad_sim.measurement_params import MeasurementConfig
from quad_sim.plant_params import PlantConfig
from quad_sim.sim_run_params import SIM_NODE_PARAMS, SimRunConfig
from quad_sim.wind import plant_wind
from rclpy.context import Context
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Bool, Header

NODE_NAME = 'quad_sim_node'
EXIT_PEER_MISSING = 3
LIVE_PARAMS = frozenset({'max_duration', 'peer_timeout', 'peer_grace_period'})
"""The parameters a ``ros2 param set`` changes mid-run; the others set up the run."""


def build_config(values: Mapping[str, Any]
                 ) -> tuple[PlantConfig, MeasurementConfig, SimRunConfig]:
    plant = PlantConfig.from_params(values, NODE_NAME)
    if plant.ideal_attitude:
        raise ConfigError(f'{NODE_NAME}.ideal_attitude: expected false: the plant of the node '
                          'graph gets wrenches, not the attitude setpoint the ideal response '
                          'follows (use it with offline_runner or monte_carlo)')
    return (plant, MeasurementConfig.from_params(values, NODE_NAME),
            SimRunConfig.from_params(values, NODE_NAME))


class QuadSimNode(GraphNode):
    """Thin ROS shell around :class:`FastQuadrotor` (plant and rotors) and its wind."""

    def __init__(self, context: Context | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.params = ParameterBinding(
            self, SIM_NODE_PARAMS, build_config, on_change=self.on_new_parameters,
            fixed=frozenset(spec.name for spec in SIM_NODE_PARAMS) - LIVE_PARAMS)
        self.plant, measured, self.run = self.params.config
        self.quad = FastQuadrotor(self.plant)
        self.wind = plant_wind(self.plant, np.random.default_rng(self.plant.seed))
        seeds = [self.plant.seed]
        self.measurement = (StateMeasurement(measured, self.run.observation_period_ns, seeds)
                            if measured.observation_on else None)
        self.odometry_noise = OdometryNoise(measured, seeds) if measured.odometry_on else None
        self.wind_force = np.zeros(3)
        self.time_ns = 0
        self.wrenches: dict[int, tuple[float, np.ndarray]] = {}
        self.statuses: dict[int, bool] = {}
        self.latest_wrench: tuple[float, np.ndarray] = (0.0, np.zeros(3))
        self.last_wrench_wall = time.monotonic()
        self.wrench_gate = InputGate(topics.WRENCH_COMMAND, topics.BODY_FRAME)
        self.status_gate = InputGate(topics.MISSION_STATUS, topics.WORLD_FRAME)
        self.absent_since: dict[str, float] = {}  # wait_for_nodes gone from the graph
        self.waiting_since = time.monotonic()
        self.round_trips: list[float] = []  # wall s from publishing a state to its wrench
        self.stepping_since = 0.0
        self.started = False
        self.clock_pub = self.publisher(ClockMsg, topics.CLOCK, STREAM_QOS)
        self.pose_pub = self.publisher(PoseStamped, topics.POSE, STREAM_QOS)
        self.twist_pub = self.publisher(TwistStamped, topics.TWIST, STREAM_QOS)
        self.odometry_pub = self.publisher(Odometry, topics.ODOMETRY, STREAM_QOS)
        self.ground_truth_pub = self.publisher(Odometry, topics.GROUND_TRUTH, STREAM_QOS)
        self.wind_pub = self.publisher(Vector3Stamped, topics.WIND, STREAM_QOS)
        self.inputs = [self.subscription(WrenchStamped, topics.WRENCH_COMMAND, self.on_wrench,
                                         raw=True)]
        self.recorder_ready = not self.run.wait_for_recorder
        if self.run.wait_for_recorder:
            self.subscription(Bool, topics.RECORDER_READY, self.on_recorder_ready, LATCHED_QOS,
                              catch_up=False)
        if self.run.stop_on_mission_complete:
            self.inputs.append(self.subscription(DiagnosticArray, topics.MISSION_STATUS,
                                                 self.on_status))
        self.start_timer = self.create_timer(0.05, self.try_start, clock=STEADY_CLOCK)
        self.created_at = time.monotonic()
        self.report_silent_peers(lambda: self.run.peer_timeout, self.awaited)
        self.create_timer(0.25, self.check_peers, clock=STEADY_CLOCK)
        mode = ('lockstep' if self.run.lockstep
                else f'real time x{self.run.realtime_factor:g}')
        self.get_logger().info(f'{mode}, physics {1e9 / self.plant.physics_step_ns:g} Hz, '
                               f'odometry {1e9 / self.plant.attitude_step_ns:g} Hz, '
                               f'pose and twist {1e9 / self.run.observation_period_ns:g} Hz, '
                               f'clock {1e9 / self.run.clock_period_ns:g} Hz, '
                               f'wind {self.plant.wind_model}, seed {self.plant.seed}; '
                               f'waiting for {list(self.run.wait_for_nodes)}')

    # -- start-up -----------------------------------------------------------------------
    def start_blocker(self) -> str | None:
        """Why step 0 cannot be published yet, or None when the graph is ready."""
        present = set(self.get_node_names())
        missing = [name for name in self.run.wait_for_nodes if name not in present]
        if missing:
            return f'nodes not up: {missing}'
        heard: set[str] = set()    # nodes that take the state (odometry or pose)
        for publisher in (self.clock_pub, self.pose_pub, self.twist_pub, self.odometry_pub,
                          self.wind_pub, self.ground_truth_pub):
            # The graph's subscriptions this publisher's QoS can serve (not, e.g., a catch-up
            # subscription asking transient-local of a best-effort publisher).
            infos = [info for info in self.get_subscriptions_info_by_topic(publisher.topic_name)
                     if serves(publisher.qos_profile, info.qos_profile)]
            matched = publisher.get_subscription_count()
            if matched < len(infos):
                return f'{publisher.topic_name}: {matched} of {len(infos)} subscriptions matched'
            if publisher in (self.pose_pub, self.odometry_pub):
                heard |= {info.node_name for info in infos}
            if publisher is self.odometry_pub and not infos:   # the inner loop's input
                return f'{publisher.topic_name}: no subscription yet'
        # The loop's inputs are volatile, so every consumer must hear step 0 (the nodes
        # awaited are the state's consumers).
        deaf = [name for name in self.run.wait_for_nodes if name not in heard]
        if deaf:
            return f'{topics.POSE} and {topics.ODOMETRY}: no subscription of {deaf} yet'
        for subscription in self.inputs:
            if subscription.get_publisher_count() == 0:
                return f'no publisher of {subscription.topic_name} matched'
        if not self.recorder_ready:
            return f'the recorder is not ready ({topics.RECORDER_READY})'
        return None

    def on_recorder_ready(self, msg: Bool) -> None:
        self.recorder_ready = self.recorder_ready or msg.data

    def try_start(self) -> None:
        """Publish step 0 once every awaited node is up and every subscription is matched."""
        if self.start_blocker() is not None:
            return
        self.start_timer.cancel()
        self.started = True
        self.get_logger().info('graph ready: step 0')
        self.stepping_since = time.monotonic()
        if not self.run.lockstep:
            self.create_timer(self.plant.attitude_step_ns * 1e-9 / self.run.realtime_factor,
                              self.free_run_step, clock=STEADY_CLOCK)
        self.publish_state()

    # -- inputs -------------------------------------------------------------------------
    def on_new_parameters(self, config: tuple[PlantConfig, MeasurementConfig, SimRunConfig]
                          ) -> None:
        self.run = config[2]   # only LIVE_PARAMS can have changed
        self.get_logger().info(f'new parameters: max_duration {self.run.max_duration_ns / 1e9:g}'
                               f' s, peer_timeout {self.run.peer_timeout:g} s, '
                               f'peer_grace_period {self.run.peer_grace_period:g} s')

    def on_wrench(self, data: bytes) -> None:
        t, (frame_id,), wrench = read_flat(data, WrenchStamped)
        values = self.admit(self.wrench_gate, t, frame_id, np.array(wrench[2:]))  # T, tau
        if values is None:
            return
        wrench = (float(values[0]), values[1:])
        self.latest_wrench = wrench
        self.last_wrench_wall = time.monotonic()
        if self.run.lockstep:
            if t == self.time_ns:
                self.round_trips.append(time.monotonic() - self.waiting_since)
            self.wrenches[t] = wrench
            self.try_advance()

    def on_status(self, msg: DiagnosticArray) -> None:
        values = {kv.key: kv.value for status in msg.status for kv in status.values}
        t = stamp_ns(msg.header.stamp)
        complete = self.admit(self.status_gate, t, msg.header.frame_id,
                              np.array([float(values.get('complete') == 'true')]))
        if complete is None:
            return
        complete = bool(complete[0])
        self.statuses[t] = complete
        if self.run.lockstep:
            self.try_advance()
        elif complete:
            self.stop(t, 'mission complete')

    # -- stepping -----------------------------------------------------------------------
    def awaiting(self) -> list[str]:
        """Return what lockstep still waits for before it integrates step ``time_ns``."""
        t = self.time_ns
        missing = [] if t in self.wrenches else [topics.WRENCH_COMMAND]
        if (self.run.stop_on_mission_complete and t % self.run.sampling_period_ns == 0
                and t not in self.statuses):
            missing.append(topics.MISSION_STATUS)
        return missing

    def try_advance(self) -> None:
        if not self.started or self.exit_code is not None or self.awaiting():
            return
        t = self.time_ns
        if self.statuses.pop(t, False):
            self.stop(t, 'mission complete')
            return
        thrust, torque = self.wrenches.pop(t)
        self.integrate(thrust, torque)

    def free_run_step(self) -> None:
        if self.exit_code is None:
            self.integrate(*self.latest_wrench)

    def integrate(self, thrust: float, torque: np.ndarray) -> None:
        """Integrate to the next step under the wrench, then publish that step's state."""
        self.quad.advance(thrust, torque, self.wind_force, self.plant.attitude_step_ns)
        self.time_ns += self.plant.attitude_step_ns
        if self.time_ns > self.run.max_duration_ns:
            limit = self.run.max_duration_ns / 1e9
            self.get_logger().error(f'mission not complete after {limit:g} s of sim time '
                                    f'(max_duration): stopping')
            self.finish(1)
            return
        self.publish_state()

    def publish_state(self) -> None:
        """
        Publish the state of step ``time_ns``: what a tick's chain waits for first.

        Order by who waits: at an observation step the pose and twist go out first (the
        waypoint manager and the guidance answer them, and the PD waits for the guidance at
        a tick), then the odometry (the PD's input), then ``/clock`` (six time sources, the
        dearest publish), the wind and the ground truth (the recorder's only). What the pose,
        twist and odometry carry is measured (module docstring).
        """
        t = self.time_ns
        stamp = ros_time(t)
        quad = self.quad
        observed = t % self.run.observation_period_ns == 0
        if observed:
            position, velocity, attitude, rates = self.observe()
            header = Header(stamp=stamp, frame_id=topics.WORLD_FRAME)
            pose = PoseStamped(header=header)
            pose.pose.position = point(position)
            pose.pose.orientation = quaternion(attitude)
            self.pose_pub.publish(pose)
            twist = TwistStamped(header=header)
            twist.twist.linear = vector3(velocity)
            twist.twist.angular = vector3(rates)
            self.twist_pub.publish(twist)
        attitude, rates, linear = quad.quaternion, quad.body_rates, quad.body_velocity
        if self.odometry_noise is not None:
            noise = self.odometry_noise.draw(np.ones(1, dtype=np.int64))[:, 0]
            attitude, rates = (values[0] for values in read_odometry(
                attitude[None], rates[None], noise))
            # the true velocity seen from the attitude the message reports: rotated back
            # with that attitude, it is the world velocity again
            linear = rotate(quat_conjugate(attitude), quad.velocity).tolist()
        odometry = odometry_bytes(t, quad.position.tolist(), attitude.tolist(), linear,
                                  rates.tolist())
        if self.run.lockstep:
            self.publish_acked(self.odometry_pub, odometry)
        else:
            self.odometry_pub.publish(odometry)
        if t % self.run.clock_period_ns == 0:
            self.clock_pub.publish(ClockMsg(clock=stamp))
        if t % self.plant.wind_period_ns == 0:
            self.wind_force = self.wind.sample()
            self.wind_pub.publish(Vector3Stamped(
                header=Header(stamp=stamp, frame_id=topics.WORLD_FRAME),
                vector=vector3(self.wind_force)))
        if observed:
            self.ground_truth_pub.publish(odometry_bytes(
                t, quad.position.tolist(), quad.quaternion.tolist(), quad.body_velocity,
                quad.body_rates.tolist()))
        self.waiting_since = time.monotonic()

    def observe(self) -> tuple[np.ndarray, ...]:
        """Return the position, velocity, attitude and body rates this observation publishes."""
        quad = self.quad
        truth = quad.position, quad.velocity, quad.quaternion, quad.body_rates
        if self.measurement is None:
            return truth
        return tuple(values[0] for values in self.measurement.observe(
            *(np.asarray(values, dtype=float)[None] for values in truth)))

    def stop(self, t: int, why: str) -> None:
        self.get_logger().info(f'{why} at t = {t / 1e9:.2f} s: stopping the simulation')
        self.finish(0)

    def finish(self, code: int) -> None:
        """End the run, reporting its pace (wall-clock figures, not results)."""
        if self.exit_code is None and self.started:
            wall = time.monotonic() - self.stepping_since
            text = (f'{self.time_ns / 1e9:.2f} s of sim time in {wall:.2f} s of wall time: '
                    f'{self.time_ns / 1e9 / wall:.2f}x real time')
            if self.round_trips:
                trips = np.array(self.round_trips) * 1e3
                text += (f'; state-to-wrench round trip median {np.median(trips):.3f} ms, '
                         f'p95 {np.percentile(trips, 95):.3f} ms over {trips.size} steps')
            self.get_logger().info(text)
        super().finish(code)

    def check_peers(self) -> None:
        """Name nodes that left the graph; give up (exit 3) on what is missing too long."""
        if self.exit_code is not None:
            return
        now = time.monotonic()
        present = set(self.get_node_names())
        for name in self.run.wait_for_nodes:
            if name in present:
                if self.absent_since.pop(name, None) is not None:
                    self.get_logger().info(f'{name} is back in the graph')
            elif self.started and name not in self.absent_since:
                self.absent_since[name] = now
                self.get_logger().warn(f'{name} left the graph at t = {self.time_ns / 1e9:.2f} s'
                                       f' of sim time: waiting up to '
                                       f'{self.run.peer_grace_period:g} s for it')
        waits = [(since, f'{name} is not in the graph')
                 for name, since in self.absent_since.items()]
        awaited = self.awaited()
        if awaited is not None:
            waits.append(awaited)
        grace = self.run.peer_grace_period
        overdue = [text for since, text in waits if now - since > grace]
        if overdue:
            gone = sorted(n for n in self.run.wait_for_nodes if n not in present)
            self.get_logger().error(f'giving up after {grace:g} s of wall time: '
                                    f"{'; '.join(overdue)}; missing nodes: {gone or 'none'}")
            self.finish(EXIT_PEER_MISSING)

    def awaited(self) -> tuple[float, str] | None:
        """Return what the run waits for, since when (see GraphNode.report_silent_peers)."""
        if not self.started:
            blocker = self.start_blocker()   # None: ready, step 0 goes out at the next try
            return None if blocker is None else (self.created_at, f'cannot start: {blocker}')
        if not self.run.lockstep:
            return self.last_wrench_wall, (f'no {topics.WRENCH_COMMAND} '
                                           f'(is attitude_pd_node running?)')
        peers = {topics.WRENCH_COMMAND: 'attitude_pd_node',
                 topics.MISSION_STATUS: 'waypoint_manager_node'}
        missing = self.awaiting()
        if not missing:
            return None
        names = ', '.join(f'{topic} (is {peers[topic]} running?)' for topic in missing)
        return self.waiting_since, f'no {names} stamped {self.time_ns / 1e9:.3f} s'


def main(argv: list[str] | None = None) -> int:
    return run_node(NODE_NAME, QuadSimNode, argv)


if __name__ == '__main__':
    sys.exit(main())
