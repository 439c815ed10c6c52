"""``quad_sim_node``: the plant, the wind and sim time (``/clock``).

Lockstep (default): it publishes the state of step t (``/clock``, ``/quad/pose``,
``/quad/twist``, and ``/quad/wind`` when the wind is redrawn) and integrates to the next step
only once it holds ``/attitude/wrench_command`` stamped t (and, at ticks, when it is to stop
on completion, ``/mission/status`` stamped t). Nothing depends on wall-clock timing. Real-time
mode (``lockstep: false``): steps at ``realtime_factor`` times wall-clock pace with the latest
wrench received. Before step 0 it waits until the nodes of ``wait_for_nodes`` are up and its
publishers are matched to every subscription the graph shows.
"""

from __future__ import annotations

import sys
import time
from typing import Any, Mapping

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped, Vector3Stamped, WrenchStamped
import numpy as np
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Bool, Header

from quad_common import topics
from quad_common.ros_conversions import point, quaternion, ros_time, stamp_ns, vector3, xyz
from quad_common.ros_main import STEADY_CLOCK, GraphNode, run_node
from quad_common.ros_params import ParameterBinding
from quad_common.ros_qos import INPUT_QOS, LATCHED_QOS, STREAM_QOS
from quad_sim.plant_params import PlantConfig
from quad_sim.quadrotor import Quadrotor
from quad_sim.rotor_allocation import RotorAllocation
from quad_sim.sim_run_params import SIM_NODE_PARAMS, SimRunConfig
from quad_sim.wind import plant_wind

NODE_NAME = 'quad_sim_node'


def build_config(values: Mapping[str, Any]) -> tuple[PlantConfig, SimRunConfig]:
    return PlantConfig.from_params(values, NODE_NAME), SimRunConfig.from_params(values, NODE_NAME)


class QuadSimNode(GraphNode):
    """Thin ROS shell around :class:`Quadrotor`, its rotors and its wind."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self.params = ParameterBinding(self, SIM_NODE_PARAMS, build_config)
        self.plant, self.run = self.params.config
        self.quad = Quadrotor(self.plant)
        self.allocation = RotorAllocation(self.plant)
        self.wind = plant_wind(self.plant, np.random.default_rng(self.plant.seed))
        self.wind_force = np.zeros(3)
        self.time_ns = 0
        self.wrenches: dict[int, tuple[float, np.ndarray]] = {}
        self.statuses: dict[int, bool] = {}
        self.latest_wrench: tuple[float, np.ndarray] = (0.0, np.zeros(3))
        self.waiting_since = time.monotonic()
        self.round_trips: list[float] = []  # wall s from publishing a state to its wrench
        self.stepping_since = 0.0
        self.started = False
        self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, STREAM_QOS)
        self.pose_pub = self.create_publisher(PoseStamped, topics.POSE, STREAM_QOS)
        self.twist_pub = self.create_publisher(TwistStamped, topics.TWIST, STREAM_QOS)
        self.wind_pub = self.create_publisher(Vector3Stamped, topics.WIND, STREAM_QOS)
        self.create_subscription(WrenchStamped, topics.WRENCH_COMMAND, self.on_wrench, INPUT_QOS)
        self.recorder_ready = not self.run.wait_for_recorder
        if self.run.wait_for_recorder:
            self.create_subscription(Bool, topics.RECORDER_READY, self.on_recorder_ready,
                                     LATCHED_QOS)
        if self.run.stop_on_mission_complete:
            self.create_subscription(DiagnosticArray, topics.MISSION_STATUS, self.on_status,
                                     INPUT_QOS)
        self.start_timer = self.create_timer(0.05, self.try_start, clock=STEADY_CLOCK)
        self.created_at = time.monotonic()
        self.report_silent_peers(self.run.peer_timeout, self.awaited)
        mode = ('lockstep' if self.run.lockstep
                else f'real time x{self.run.realtime_factor:g}')
        self.get_logger().info(f'{mode}, physics {1e9 / self.plant.physics_step_ns:g} Hz, '
                               f'state {1e9 / self.plant.attitude_step_ns:g} Hz, '
                               f'wind {self.plant.wind_model}, seed {self.plant.seed}; '
                               f'waiting for {list(self.run.wait_for_nodes)}')

    # -- start-up -----------------------------------------------------------------------
    def start_blocker(self) -> str | None:
        """Why step 0 cannot be published yet, or None when the graph is ready."""
        present = set(self.get_node_names())
        missing = [name for name in self.run.wait_for_nodes if name not in present]
        if missing:
            return f'nodes not up: {missing}'
        for publisher in (self.clock_pub, self.pose_pub, self.twist_pub, self.wind_pub):
            seen = self.count_subscribers(publisher.topic_name)
            matched = publisher.get_subscription_count()
            needed = publisher in (self.pose_pub, self.twist_pub)  # the loop's inputs
            if (needed and seen == 0) or matched < seen:
                return f'{publisher.topic_name}: {matched} of {seen} subscriptions matched'
        if self.count_publishers(topics.WRENCH_COMMAND) == 0:
            return f'no publisher of {topics.WRENCH_COMMAND}'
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
    def on_wrench(self, msg: WrenchStamped) -> None:
        wrench = (msg.wrench.force.z, xyz(msg.wrench.torque))
        self.latest_wrench = wrench
        if self.run.lockstep:
            t = stamp_ns(msg.header.stamp)
            if t == self.time_ns:
                self.round_trips.append(time.monotonic() - self.waiting_since)
            self.wrenches[t] = wrench
            self.try_advance()

    def on_status(self, msg: DiagnosticArray) -> None:
        values = {kv.key: kv.value for status in msg.status for kv in status.values}
        complete = values.get('complete') == 'true'
        t = stamp_ns(msg.header.stamp)
        self.statuses[t] = complete
        if self.run.lockstep:
            self.try_advance()
        elif complete:
            self.stop(t, 'mission complete')

    # -- stepping -----------------------------------------------------------------------
    def awaiting(self) -> list[str]:
        """What lockstep still waits for before it integrates step ``time_ns``."""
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
        rotor_command = self.allocation.rotor_speeds(thrust, torque)
        self.quad.advance(rotor_command, self.wind_force, self.plant.attitude_step_ns)
        self.time_ns += self.plant.attitude_step_ns
        if self.time_ns > self.run.max_duration_ns:
            limit = self.run.max_duration_ns / 1e9
            self.get_logger().error(f'mission not complete after {limit:g} s of sim time '
                                    f'(max_duration): stopping')
            self.finish(1)
            return
        self.publish_state()

    def publish_state(self) -> None:
        t = self.time_ns
        stamp = ros_time(t)
        if t % self.plant.wind_period_ns == 0:
            self.wind_force = self.wind.sample()
            self.wind_pub.publish(Vector3Stamped(
                header=Header(stamp=stamp, frame_id=topics.WORLD_FRAME),
                vector=vector3(self.wind_force)))
        self.clock_pub.publish(ClockMsg(clock=stamp))
        header = Header(stamp=stamp, frame_id=topics.WORLD_FRAME)
        pose = PoseStamped(header=header)
        pose.pose.position = point(self.quad.position)
        pose.pose.orientation = quaternion(self.quad.quaternion)
        self.pose_pub.publish(pose)
        twist = TwistStamped(header=header)
        twist.twist.linear = vector3(self.quad.velocity)
        twist.twist.angular = vector3(self.quad.body_rates)
        self.twist_pub.publish(twist)
        self.waiting_since = time.monotonic()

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

    def awaited(self) -> tuple[float, str] | None:
        """What lockstep waits for, since when (see GraphNode.report_silent_peers)."""
        if not self.run.lockstep:
            return None
        if not self.started:
            return self.created_at, f'cannot start: {self.start_blocker()}'
        peers = {topics.WRENCH_COMMAND: 'attitude_pd_node',
                 topics.MISSION_STATUS: 'waypoint_manager_node'}
        missing = self.awaiting()
        if not missing:
            return None
        names = ', '.join(f'{topic} (is {peers[topic]} running?)' for topic in missing)
        return self.waiting_since, f'no {names} stamped {self.time_ns / 1e9:.2f} s'


def main(argv: list[str] | None = None) -> int:
    return run_node(NODE_NAME, QuadSimNode, argv)


if __name__ == '__main__':
    sys.exit(main())
